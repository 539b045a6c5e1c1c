"""Caging-based robustness scores, as pure functions of geometry and state.

No simulator is imported here: the environments call these functions with tool geometry
and object pose, and the energy-margin estimator takes the simulator as a callback.
"""
