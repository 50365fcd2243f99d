"""What a vehicle can do, the measure of the scenarios' vehicle-relative magnitudes
(docs/vehicles.md): its lateral authority, the factor on a scenario's wind speeds, the steadiest
wind it holds against."""

from __future__ import annotations

import math

from quad_env.params import HUMMINGBIRD, QuadParams
from quad_env.tasks import Envelope

#: The vehicle the scenarios' magnitudes are stated for (module docstring).
REFERENCE_VEHICLE = HUMMINGBIRD


def lateral_authority(params: QuadParams) -> float:
    """The largest steady horizontal acceleration [m/s^2] the vehicle holds at constant height: its
    thrust tilted to the env's default tilt limit (70 deg), or less where its rotors cannot give
    the thrust that tilt asks (sqrt(a_max^2 - g^2), a_max = 4 F_max / m)."""
    g = params.gravity
    by_thrust = math.sqrt(max((params.total_thrust_max / params.mass) ** 2 - g * g, 0.0))
    return min(g * math.tan(Envelope().max_tilt), by_thrust)


def wind_scale(params: QuadParams) -> float:
    """The factor on a scenario's wind speeds on ``params``' vehicle: its wind force per unit mass
    (D / m) k W takes the share of its :func:`lateral_authority` that W takes of the
    Hummingbird's (1 there; 0.41 on the Crazyflie, whose thrust, 1.53 times its weight, allows 1.16 g
    sideways against the Hummingbird's 2.75 g by its tilt)."""
    ref = REFERENCE_VEHICLE
    authority = lateral_authority(params) / lateral_authority(ref)
    if params.drag[0] <= 0.0:  # no drag, no wind force: the factor does nothing
        return authority
    drag = (ref.drag[0] / ref.mass) / (params.drag[0] / params.mass)
    return authority * drag


def max_mass_ratio(params: QuadParams) -> float:
    """The heaviest plant relative to its thrust (mass scale / thrust scale) on which ``params``'
    vehicle still flies the built-in references at its speed within 90 % of its rotors' thrust
    (the rule of :func:`quad_env.references.vehicle_speed`): 1.3 on the Crazyflie, whose speed the
    suites' 30 % payload sets, 7.0 on the Hummingbird. A randomised plant draw past it is drawn
    again (:class:`quad_env.scenarios.DomainRandomization`): an episode no controller can fly (the
    Crazyflie at 1.38 times its mass on 0.9 of its thrust cannot climb) measures nothing. A vehicle
    no named reference suits (it cannot hover within 90 % of its thrust) gets the ratio at hover."""
    import warnings

    from quad_env.references import SPEED_THRUST_SHARE, Figure8, vehicle_speed

    fig = Figure8()
    with warnings.catch_warnings():  # the env that flies a reference says what vehicle_speed finds
        warnings.simplefilter("ignore")
        try:
            peak = fig.b * (2.0 * fig.omega * vehicle_speed(params)) ** 2
        except ValueError:  # no named reference suits the vehicle: the ratio at which it hovers
            peak = 0.0
    return SPEED_THRUST_SHARE * params.total_thrust_max / (params.mass * (params.gravity + peak))


def max_wind(params: QuadParams, max_tilt: float) -> float:
    """The steadiest wind [m/s] a vehicle can hold against: its linear drag d_xy w, balanced by the
    thrust's horizontal part at hover, tilts the thrust axis by atan(d_xy w / (m g)); past
    ``max_tilt`` the episode ends, and past sqrt((4 F_max)^2 - (m g)^2) its rotors cannot give the
    horizontal force, so no controller flies a faster wind (inf without drag)."""
    d = min(params.drag[0], params.drag[1])
    by_thrust = math.sqrt(max(params.total_thrust_max**2 - params.hover_thrust**2, 0.0))
    return math.inf if d <= 0.0 else min(params.hover_thrust * math.tan(max_tilt), by_thrust) / d
