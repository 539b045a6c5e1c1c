"""``python -m codesign ...``: the ``codesign`` command, run by this interpreter.

Unlike the console script, it puts the current folder on ``sys.path``, so an env id of
the form ``"my_env:my/Env-v0"`` finds a ``my_env.py`` lying beside you.
"""

from codesign.cli import main

raise SystemExit(main())
