"""The go-to-goal law's heading loop, linearised: when a delay makes it oscillate.

Far from a waypoint the law turns the heading error ``alpha`` at ``-k_alpha alpha``
through the robot's dead time (:func:`heading_delay_limit`: the continuous pure-delay
limit; :func:`heading_loop_root`: the sampled loop on eq. (5)'s theta line); near a
waypoint the bearing term adds a rate that destabilises it (:func:`unstable_radius`).
Notebook 12 sets these beside the heading limit cycle of the camera-fed robot.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import PAPER_MODEL, RobotModel

__all__ = ["heading_delay_limit", "heading_loop_root", "unstable_radius"]


def heading_delay_limit(k_alpha: float) -> tuple[float, float]:
    """The dead time at which the law's heading loop, far from a waypoint, turns unstable.

    Far from a waypoint the heading error obeys ``d alpha / dt = -k_alpha alpha(t - tau)``
    (a pure delay on an integrator, continuous time); its characteristic equation
    ``s + k_alpha e^(-s tau) = 0`` has roots on the imaginary axis ``s = j w`` when
    ``w = k_alpha`` and ``w tau = pi / 2``.

    Parameters
    ----------
    k_alpha : float
        Heading gain of the law [1/s], positive.

    Returns
    -------
    tau_c : float
        The critical dead time ``pi / (2 k_alpha)`` [s].
    period : float
        The period of the oscillation there, ``2 pi / k_alpha`` [s].
    """
    if not (np.isfinite(k_alpha) and k_alpha > 0):
        raise ValueError(f"k_alpha must be a positive gain [1/s], got {k_alpha!r}.")
    return float(np.pi / (2 * k_alpha)), float(2 * np.pi / k_alpha)


def heading_loop_root(k_alpha: float, delay: int, bearing_rate: float = 0.0,
                      model: RobotModel = PAPER_MODEL) -> tuple[float, float]:
    """Largest closed-loop root of the law's heading loop, linearised, behind a dead time.

    For small heading errors ``alpha``, with the goal ahead at distance ``rho``
    and the robot at speed ``v``: the bearing to the goal turns at
    ``c alpha`` with ``c = v / rho`` (``bearing_rate``), the law asks
    ``omega = (k_alpha + c) alpha`` (both its terms, linearised), and the heading
    follows ``omega`` through the theta line of ``model``: ``delay`` samples late,
    through its velocity pole ``p``, at the steady gain :class:`WheelMap`
    matches. With ``dt`` the sample time the characteristic equation is::

        (z - 1 - c dt) (z - p) z^(delay - 2) + (1 - p) dt (k_alpha + c) = 0

    Far from the goal (``c = 0``) this is the heading loop alone; its
    continuous-time, pure-delay version ``d alpha / dt = -k_alpha alpha(t - tau)``
    oscillates without decay at ``tau = pi / (2 k_alpha)``, with period
    ``2 pi / k_alpha``.

    Parameters
    ----------
    k_alpha : float
        Decay rate of the heading error [1/s].
    delay : int
        Dead time [samples], >= 2.
    bearing_rate : float
        ``c = v / rho`` [1/s], >= 0 (0: far from the goal).
    model : RobotModel
        The theta line (eq. 5 by default) and the sample time.

    Returns
    -------
    modulus : float
        ``|z|`` of the largest root [-]: below 1 a heading swing decays, from 1 on
        it does not (the linearised loop is unstable).
    period : float
        Period of that root's oscillation [s] (inf for a real root).
    """
    if isinstance(delay, bool) or int(delay) != delay or delay < 2:
        raise ValueError(f"delay must be a whole number of samples >= 2, got {delay!r}.")
    if not (np.isfinite(k_alpha) and k_alpha > 0):
        raise ValueError(f"k_alpha must be a positive number [1/s], got {k_alpha!r}.")
    if not (np.isfinite(bearing_rate) and bearing_rate >= 0):
        raise ValueError(f"bearing_rate must be a number >= 0 [1/s] (v / rho), got "
                         f"{bearing_rate!r}.")
    return _loop_root(float(k_alpha), int(delay), float(bearing_rate), _theta_pole(model),
                      model.dt)


def _theta_pole(model):
    """The velocity pole of the theta line of ``model`` [-]."""
    a1, a2 = model.coefficients.loc[["a1", "a2"], "theta"]
    return float(np.real(min(np.roots([1.0, -a1, -a2]), key=abs)))


def _loop_root(k_alpha, delay, c, p, dt):
    """``(|z|, period)`` of the largest root of :func:`heading_loop_root`'s equation."""
    poly = np.r_[np.polymul([1.0, -1.0 - c * dt], [1.0, -p]), np.zeros(delay - 2)]
    poly[-1] += (1 - p) * dt * (k_alpha + c)
    roots = np.roots(poly)
    z = roots[np.argmax(np.abs(roots))]
    angle = abs(float(np.angle(z)))
    return float(abs(z)), 2 * math.pi / angle * dt if angle > 1e-12 else math.inf


def unstable_radius(k_rho: float, k_alpha: float, v_max: float, delay: int,
                    model: RobotModel = PAPER_MODEL) -> float:
    """Distance to a waypoint within which the linearised heading loop is unstable.

    Near a waypoint the bearing term of :func:`heading_loop_root` is
    ``c = min(v_max, k_rho rho) / rho``: ``v_max / rho`` beyond ``v_max / k_rho``,
    ``k_rho`` within. The returned ``rho`` is where ``|z|`` reaches 1 (the root
    grows with ``c``, found by bisection); within it a small heading swing grows
    instead of decaying.

    Parameters
    ----------
    k_rho : float
        Speed per distance of the law [1/s].
    k_alpha : float
        Decay rate of the heading error [1/s].
    v_max : float
        Speed limit of the law [px/s].
    delay : int
        Dead time [samples], >= 2.
    model : RobotModel
        The theta line and the sample time.

    Returns
    -------
    float
        [px]; 0 when the loop is stable at every distance, inf when it is
        unstable even far from any waypoint.
    """
    for name, value in (("k_rho", k_rho), ("v_max", v_max)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}.")
    heading_loop_root(k_alpha, delay, 0.0, model)                     # checks the inputs
    p, dt, delay = _theta_pole(model), model.dt, int(delay)

    def modulus(c):
        return _loop_root(float(k_alpha), delay, c, p, dt)[0]

    if modulus(0.0) >= 1:
        return math.inf
    if modulus(float(k_rho)) < 1:
        return 0.0
    low, high = 0.0, float(k_rho)
    for _ in range(40):
        mid = (low + high) / 2
        low, high = (mid, high) if modulus(mid) < 1 else (low, mid)
    return float(v_max / high)
