"""The compensation schemes: what a controller is fed in place of the late measurement.

One vocabulary for every loop of the repository (the heading loops of sections 6-7, the
robot trials and the position controller):

``"none"``
    the camera's measurement itself (no compensation);
``"predictor"``
    the recursive d-step predictor of section 5 (Fig. 8, eq. 5);
``"smith"``
    the Smith predictor (heading loops only);
``"observer"``
    the predictor started from an observer's filtered state
    (:mod:`paperlib.prediction`; robot trials and position control);
``"adaptive"``
    the predictor whose channel gain is re-estimated in the loop, with the PI
    retuned to it (:class:`paperlib.orientation.adaptive.AdaptiveGain`; robot trials,
    beyond the paper).

Each runner accepts the subset it implements: :data:`SCHEMES` for the
:class:`~paperlib.orientation.controller.LoopController` and every heading loop on the
model, :data:`ROBOT_SCHEMES` for :func:`~paperlib.orientation.fleet_runner.fleet_closed_loop`,
:data:`PATH_SCHEMES` for :func:`paperlib.position.runs.follow_paths`. The figures draw
each scheme in one style (:data:`paperlib.figures.common.SCHEME_STYLE`).
"""

__all__ = ["PATH_SCHEMES", "ROBOT_SCHEMES", "SCHEMES", "SCHEME_LABELS"]

#: Readable name of each scheme (what the controller is fed), for tables and printed text.
SCHEME_LABELS: dict[str, str] = {"none": "camera (no compensation)",
                                 "predictor": "eq. (5) predictor",
                                 "smith": "Smith predictor",
                                 "observer": "observer predictor",
                                 "adaptive": "adaptive predictor"}

#: Schemes of the PI loop's controller (:class:`~paperlib.orientation.controller.LoopController`).
SCHEMES: tuple[str, ...] = ("none", "predictor", "smith")

#: Schemes of the robot trials: the controller's, ``"observer"`` (the predictor
#: started from a :class:`paperlib.prediction.ThetaObserver` state) and ``"adaptive"``
#: (its gain re-estimated online, :class:`paperlib.orientation.adaptive.AdaptiveGain`).
ROBOT_SCHEMES: tuple[str, ...] = (*SCHEMES, "observer", "adaptive")

#: What the position controller is fed, in the order the notebooks show them.
PATH_SCHEMES: tuple[str, ...] = ("none", "predictor", "observer")
