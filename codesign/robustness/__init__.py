"""Caging-based robustness scores, as pure functions of geometry and state.

No simulator is imported here: the environments call these functions with tool geometry
and object pose, and the energy-margin estimator takes the simulator as a callback.
"""

from codesign.robustness.energy_bounded import energy_bounded_score
from codesign.robustness.energy_margin import energy_margin_score
from codesign.robustness.partial_caging import partial_caging_score

__all__ = ["energy_bounded_score", "energy_margin_score", "partial_caging_score"]
