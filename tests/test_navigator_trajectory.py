"""Setpoint generators (straight line, circle) and the shape of the take-off, hold, land, return and
orbit setpoints, each driven by a vehicle that follows its setpoints exactly."""

import math
from itertools import pairwise

import pytest

from firmware_model.control.position import TrajectorySetpoint
from firmware_model.navigator.hold import Hold
from firmware_model.navigator.land import Land, LandSpeeds
from firmware_model.navigator.orbit import Orbit, OrbitYaw
from firmware_model.navigator.rtl import ReturnToLaunch
from firmware_model.navigator.state import NavState
from firmware_model.navigator.takeoff import Takeoff
from firmware_model.navigator.trajectory import Circle, StraightLine

DT = 0.02  # the 50 Hz navigator rate
HOME = (0.0, 0.0, 0.0)


def _norm(v):
    return math.sqrt(sum(x * x for x in v))


def _state(t=0.0, position=(0.0, 0.0, -5.0), velocity=(0.0, 0.0, 0.0), yaw=0.0, landed=False, home=HOME):
    return NavState(t, position, velocity, yaw, landed, home)


def _follow(s: NavState, sp: TrajectorySetpoint, dt: float = DT) -> NavState:
    """The next state of a vehicle that is where its setpoint says (integrating the velocity on axes that
    have no position), stopped by the ground at home height."""
    pos = [x + (0.0 if math.isnan(v) else v) * dt if math.isnan(p) else p
           for p, x, v in zip(sp.position, s.position, sp.velocity)]
    pos[2] = min(pos[2], s.home[2])
    vel = tuple((a - b) / dt for a, b in zip(pos, s.position))
    yaw = s.yaw if math.isnan(sp.yaw) else sp.yaw
    return NavState(s.time + dt, tuple(pos), vel, yaw, pos[2] >= s.home[2], s.home)


def _profile(line: StraightLine, dt: float = DT, limit: int = 100_000):
    """Positions and speeds until the line is done, plus one step past the end."""
    out = []
    for _ in range(limit):
        pos, vel, _ = line.step(dt)
        out.append((pos, _norm(vel)))
        if line.done and out[-1][1] == 0.0:
            return out
    raise AssertionError("the line never finished")


# -- straight line ------------------------------------------------------------------------------

@pytest.mark.parametrize("goal, speed, accel, dt", [((10.0, 5.0, -3.0), 4.0, 2.0, 0.02),
                                                     ((0.3, 0.0, 0.0), 5.0, 3.0, 0.02),
                                                     ((-40.0, 25.0, 0.0), 12.0, 4.0, 0.02),
                                                     ((0.0, 0.0, -7.0), 1.5, 3.0, 0.004),
                                                     ((3.0, -2.0, 1.0), 0.7, 0.5, 0.01)])
def test_line_reaches_the_goal_within_speed_and_acceleration(goal, speed, accel, dt):
    start = (1.0, 2.0, -1.0)
    goal = tuple(s + g for s, g in zip(start, goal))
    line = StraightLine(start, goal, speed, accel)
    profile = _profile(line, dt)
    assert profile[-1][0] == goal and profile[-1][1] == 0.0  # there exactly, and stopped
    speeds = [0.0] + [v for _, v in profile]
    assert max(speeds) <= speed + 1e-9
    assert max(abs(b - a) for a, b in pairwise(speeds)) <= accel * dt * (1 + 1e-9)
    # Always on the segment, never going back.
    along = [math.dist(start, p) for p, _ in profile]
    assert all(b >= a - 1e-12 for a, b in pairwise(along))
    for p, _ in profile:
        assert math.dist(start, p) + math.dist(p, goal) == pytest.approx(line.length, abs=1e-9)
    # About as quick as the trapezoid allows: distance at speed plus the ramps (or a triangle).
    d = line.length
    ideal = d / speed + speed / accel if d > speed * speed / accel else 2.0 * math.sqrt(d / accel)
    assert ideal <= len(profile) * dt <= ideal + 0.05 * ideal + 4 * dt


def test_line_velocity_points_along_it_and_matches_the_motion():
    line = StraightLine((0.0, 0.0, 0.0), (6.0, 8.0, 0.0), 3.0, 2.0)
    prev = (0.0, 0.0, 0.0)
    for _ in range(100):
        pos, vel, acc = line.step(DT)
        assert vel[0] * 8.0 == pytest.approx(vel[1] * 6.0)  # along (0.6, 0.8)
        assert tuple((a - b) / DT for a, b in zip(pos, prev)) == pytest.approx(vel)
        assert abs(_norm(acc)) <= 2.0 + 1e-9
        prev = pos


def test_line_starts_at_its_initial_speed_capped_at_the_cruise_speed():
    line = StraightLine((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), 5.0, 2.0, initial_speed=4.0)
    assert _norm(line.step(DT)[1]) == pytest.approx(4.0 + 2.0 * DT)
    fast = StraightLine((0.0, 0.0, 0.0), (100.0, 0.0, 0.0), 5.0, 2.0, initial_speed=9.0)
    assert _norm(fast.step(DT)[1]) == pytest.approx(5.0)


def test_line_speed_change_takes_effect_at_the_acceleration_limit():
    line = StraightLine((0.0, 0.0, 0.0), (200.0, 0.0, 0.0), 8.0, 2.0)
    for _ in range(300):
        line.step(DT)
    assert line.v == pytest.approx(8.0)
    line.set_speed(3.0)
    speeds = [_norm(line.step(DT)[1]) for _ in range(200)]
    assert speeds[0] == pytest.approx(8.0 - 2.0 * DT)
    assert speeds[-1] == pytest.approx(3.0)
    assert all(b <= a + 1e-12 for a, b in pairwise(speeds))


def test_zero_length_line_is_done_at_once():
    line = StraightLine((1.0, 2.0, 3.0), (1.0, 2.0, 3.0), 5.0, 2.0)
    assert line.done
    pos, vel, acc = line.step(DT)
    assert pos == (1.0, 2.0, 3.0) and vel == (0.0, 0.0, 0.0) and acc == (0.0, 0.0, 0.0)


def test_line_setpoint_carries_the_yaw():
    sp = StraightLine((0.0, 0.0, 0.0), (10.0, 0.0, 0.0), 5.0, 2.0).setpoint(DT, yaw=1.2)
    assert isinstance(sp, TrajectorySetpoint) and sp.yaw == 1.2 and sp.position[0] > 0.0


# -- circle -------------------------------------------------------------------------------------

def _run_circle(circle, seconds):
    return [circle.step(DT) for _ in range(round(seconds / DT))]


@pytest.mark.parametrize("direction", [1, -1])
def test_circle_keeps_radius_altitude_and_speed(direction):
    centre, r = (3.0, -4.0), 2.0
    circle = Circle(centre, r, 1.0, -6.0, start_angle=0.3, direction=direction, accel=1.0)
    steps = _run_circle(circle, 20.0)
    for pos, vel, acc in steps:
        assert math.hypot(pos[0] - centre[0], pos[1] - centre[1]) == pytest.approx(r, abs=1e-9)
        assert pos[2] == -6.0 and vel[2] == 0.0
    speeds = [_norm(v) for _, v, _ in steps]
    assert speeds[0] == pytest.approx(1.0 * DT)  # ramps up from rest at accel
    assert max(speeds) <= 1.0 + 1e-12
    assert all(s == pytest.approx(1.0) for s in speeds[round(1.0 / DT):])
    # Centripetal acceleration v^2 / r towards the centre.
    pos, vel, acc = steps[-1]
    inward = ((centre[0] - pos[0]) / r, (centre[1] - pos[1]) / r)
    assert acc[0] * inward[0] + acc[1] * inward[1] == pytest.approx(1.0 / r)


@pytest.mark.parametrize("direction, sign", [(1, 1.0), (-1, -1.0)])
def test_positive_direction_is_clockwise_seen_from_above(direction, sign):
    # Seen from above with north up and east right, clockwise runs north -> east -> south -> west.
    circle = Circle((0.0, 0.0), 5.0, 2.0, -3.0, start_angle=0.0, direction=direction)
    pos, vel, _ = _run_circle(circle, 1.0)[-1]
    assert pos[0] > 0.0 and sign * pos[1] > 0.0  # left north towards the east (clockwise) or west
    # Turning about +z (down) is clockwise from above: (r x v)_z > 0.
    assert sign * (pos[0] * vel[1] - pos[1] * vel[0]) > 0.0
    assert sign * circle.yawspeed() > 0.0


def test_circle_velocity_is_the_derivative_of_its_position():
    circle = Circle((1.0, 1.0), 3.0, 2.0, 0.0, start_angle=2.0, direction=-1, accel=10.0)
    steps = _run_circle(circle, 5.0)
    for (p0, _, _), (p1, v1, _) in pairwise(steps[100:]):
        # The chord over one step against the tangent at its end: equal to within v * w * dt.
        assert ((p1[0] - p0[0]) / DT, (p1[1] - p0[1]) / DT) == pytest.approx(v1[:2], abs=2.0 * 2.0 / 3.0 * DT)


@pytest.mark.parametrize("turns", [1.0, 2.0, 0.5])
def test_circle_counts_turns_and_stops(turns):
    circle = Circle((0.0, 0.0), 2.0, 1.0, -1.0, start_angle=0.0, turns=turns, accel=2.0)
    start = circle.angle
    n = 0
    while not circle.done:
        circle.step(DT)
        n += 1
        assert n < 10_000
    turned = (circle.angle - start) / (2.0 * math.pi)
    assert turned == pytest.approx(turns, abs=(1.0 / 2.0) * DT / (2 * math.pi))  # within one step's angle
    assert n * DT == pytest.approx(2.0 * math.pi * 2.0 * turns / 1.0 + 0.25, abs=0.1)  # 0.25 s lost ramping up
    pos, vel, _ = circle.step(DT)
    assert vel == (0.0, 0.0, 0.0) and circle.step(DT)[0] == pos  # parked where it ended


def test_circle_without_a_turn_count_runs_on():
    circle = Circle((0.0, 0.0), 2.0, 1.0, 0.0, start_angle=0.0)
    _run_circle(circle, 60.0)
    assert not circle.done and circle.travelled > 4 * 2 * math.pi


@pytest.mark.parametrize("direction", [1, -1])
def test_circle_yaw_helpers(direction):
    circle = Circle((2.0, 3.0), 4.0, 1.5, 0.0, start_angle=1.0, direction=direction)
    pos, vel, _ = _run_circle(circle, 3.0)[-1]
    assert circle.tangent_yaw() == pytest.approx(math.atan2(vel[1], vel[0]))
    assert circle.centre_yaw() == pytest.approx(math.atan2(3.0 - pos[1], 2.0 - pos[0]))
    assert circle.yawspeed() == pytest.approx(direction * 1.5 / 4.0)


# -- take-off -----------------------------------------------------------------------------------

def test_takeoff_on_the_ground_asks_to_climb_then_follows_a_climb_profile():
    s = _state(position=(1.0, 2.0, 0.0), landed=True, yaw=0.5)
    takeoff = Takeoff(s, target_z=-3.0, climb_speed=1.5, accel=3.0, yaw=0.5)
    sp = takeoff.update(s, DT)
    assert sp.position[:2] == (1.0, 2.0) and math.isnan(sp.position[2])
    assert sp.velocity == (0.0, 0.0, -1.5) and sp.yaw == 0.5
    assert not takeoff.done
    # Airborne, climbing at 0.4 m/s: the profile starts from there, at that speed.
    s = _state(position=(1.0, 2.0, -0.1), velocity=(0.0, 0.0, -0.4))
    sp = takeoff.update(s, DT)
    assert sp.position[2] == pytest.approx(-0.1 - (0.4 + 3.0 * DT) * DT)
    assert sp.velocity[2] == pytest.approx(-(0.4 + 3.0 * DT))
    for _ in range(500):
        s = _follow(s, sp)
        sp = takeoff.update(s, DT)
        assert sp.position[:2] == (1.0, 2.0) and -sp.velocity[2] <= 1.5 + 1e-9
        if takeoff.done:
            break
    assert takeoff.done and sp.position[2] == -3.0


def test_takeoff_is_done_only_once_the_vehicle_is_at_the_altitude():
    s = _state(position=(0.0, 0.0, -2.9))
    takeoff = Takeoff(s, target_z=-3.0, climb_speed=1.0, accel=3.0, yaw=0.0)
    for _ in range(100):
        takeoff.update(s, DT)  # the vehicle does not move
    assert not takeoff.done
    takeoff.update(_state(position=(0.0, 0.0, -2.95)), DT)
    assert takeoff.done


# -- hold ---------------------------------------------------------------------------------------

def test_hold_at_rest_holds_here():
    s = _state(position=(1.0, 2.0, -3.0), yaw=0.7)
    sp = Hold(s, 3.0).update(s, DT)
    assert sp.position == (1.0, 2.0, -3.0) and sp.velocity == (0.0, 0.0, 0.0) and sp.yaw == 0.7


def test_hold_while_moving_brakes_to_where_braking_stops():
    s = _state(position=(0.0, 0.0, -3.0), velocity=(4.0, 0.0, 0.0))
    hold = Hold(s, 2.0)
    assert hold.point == pytest.approx((4.0, 0.0, -3.0))  # v^2 / (2 a)
    sp = hold.update(s, DT)
    assert sp.velocity[0] == pytest.approx(4.0, abs=2.0 * DT + 1e-9)  # no step in speed
    speeds = [sp.velocity[0]]
    for _ in range(300):
        s = _follow(s, sp)
        sp = hold.update(s, DT)
        speeds.append(sp.velocity[0])
    assert sp.position == pytest.approx((4.0, 0.0, -3.0)) and sp.velocity == (0.0, 0.0, 0.0)
    assert all(b <= a + 1e-12 for a, b in pairwise(speeds))


def test_hold_along_a_line_finishes_it_at_its_goal():
    line = StraightLine((0.0, 0.0, -3.0), (10.0, 0.0, -3.0), 5.0, 3.0)
    for _ in range(120):
        pos, vel, _ = line.step(DT)
    s = _state(position=pos, velocity=vel)
    hold = Hold(s, 3.0, along=line)
    assert hold.point == (10.0, 0.0, -3.0)
    sp = hold.update(s, DT)
    assert sp.position[0] == pytest.approx(pos[0] + vel[0] * DT, abs=3.0 * DT * DT + 1e-9)  # carries on
    for _ in range(200):
        sp = hold.update(s, DT)
    assert sp.position == (10.0, 0.0, -3.0) and sp.velocity == (0.0, 0.0, 0.0)


def test_hold_go_to_faces_the_travel_or_the_requested_yaw():
    s = _state(position=(0.0, 0.0, -3.0), yaw=0.0)
    hold = Hold(s, 3.0)
    hold.go_to(s, (0.0, 10.0, -3.0), 2.0, 1.0)
    assert hold.yaw == pytest.approx(math.pi / 2)
    speeds = []
    sp = hold.update(s, DT)
    for _ in range(1000):
        speeds.append(_norm(sp.velocity))
        s = _follow(s, sp)
        sp = hold.update(s, DT)
    assert max(speeds) == pytest.approx(2.0) and sp.position == (0.0, 10.0, -3.0) and sp.yaw == hold.yaw
    hold.go_to(s, (0.0, 0.0, -3.0), 2.0, 1.0, yaw=0.25)
    assert hold.yaw == 0.25
    hold.go_to(s, (0.5, 10.0, -4.0), 2.0, 1.0)  # a short hop: keep the heading
    assert hold.yaw == 0.25


# -- land ---------------------------------------------------------------------------------------

SPEEDS = LandSpeeds(max_down=1.5, land=0.7, crawl=0.3, alt1=10.0, alt2=5.0, alt3=1.0)


@pytest.mark.parametrize("height, speed", [(30.0, 1.5), (10.1, 1.5), (10.0, 1.5), (7.5, 1.1), (5.0, 0.7),
                                           (3.0, 0.7), (1.01, 0.7), (1.0, 0.3), (0.2, 0.3), (-0.5, 0.3)])
def test_land_speed_by_height(height, speed):
    assert SPEEDS.at(height) == pytest.approx(speed)


def test_land_descends_on_the_spot_with_a_free_altitude():
    s = _state(position=(2.0, 3.0, -20.0), yaw=1.0)
    land = Land(s, SPEEDS, cruise=5.0, accel=3.0)
    speeds = []
    sp = land.update(s, DT)
    for _ in range(5000):
        assert sp.position[:2] == (2.0, 3.0) and math.isnan(sp.position[2])
        assert sp.velocity[:2] == (0.0, 0.0) and sp.yaw == 1.0
        assert sp.velocity[2] == pytest.approx(SPEEDS.at(s.height))
        speeds.append(sp.velocity[2])
        s = _follow(s, sp)
        if s.landed:
            break
        sp = land.update(s, DT)
    assert s.landed
    assert speeds[0] == 1.5 and speeds[-1] == 0.3
    assert all(b <= a + 1e-12 for a, b in pairwise(speeds))  # slower and slower


def test_land_entered_while_moving_brakes_to_a_stop_first():
    s = _state(position=(0.0, 0.0, -6.0), velocity=(3.0, -1.0, 0.0))
    land = Land(s, SPEEDS, cruise=5.0, accel=2.0)
    stop = (3.0 * math.hypot(3.0, 1.0) / 4.0, -1.0 * math.hypot(3.0, 1.0) / 4.0)  # v |v| / (2 a)
    assert land.spot == pytest.approx(stop)
    sp = land.update(s, DT)
    assert _norm(sp.velocity) == pytest.approx(math.hypot(3.0, 1.0), abs=2.0 * DT + 1e-9)  # no step in speed
    xs = []
    while not math.isnan(sp.position[2]):  # braking, altitude held
        assert sp.position[2] == -6.0
        xs.append(sp.position[0])
        s = _follow(s, sp)
        sp = land.update(s, DT)
    assert all(b >= a for a, b in pairwise(xs))  # never pulled back towards the entry point
    assert sp.position[:2] == pytest.approx(stop) and sp.velocity[2] == pytest.approx(SPEEDS.at(6.0))


def test_land_at_a_target_flies_there_first_at_the_same_altitude():
    s = _state(position=(0.0, 0.0, -8.0))
    land = Land(s, SPEEDS, cruise=4.0, accel=2.0, target=(20.0, 0.0, -100.0))
    sp = land.update(s, DT)
    while not math.isnan(sp.position[2]):  # approach: a full position at the current altitude
        assert sp.position[2] == -8.0 and sp.velocity[0] >= 0.0
        s = _follow(s, sp)
        sp = land.update(s, DT)
    assert s.position[:2] == pytest.approx((20.0, 0.0))
    assert sp.position[:2] == (20.0, 0.0) and sp.velocity[2] == pytest.approx(SPEEDS.at(8.0))


# -- return to launch ---------------------------------------------------------------------------

def _fly(task, s, seconds):
    """Follow the task's setpoints; the (phase, state, setpoint) seen each cycle."""
    seen = []
    for _ in range(round(seconds / DT)):
        sp = task.update(s, DT)
        seen.append((getattr(task, "phase", ""), s, sp))
        s = _follow(s, sp)
        if s.landed:
            break
    return seen


def test_rtl_from_low_climbs_first_then_flies_home_then_lands():
    s = _state(position=(30.0, -40.0, -5.0), yaw=0.0)
    rtl = ReturnToLaunch(s, return_alt=15.0, cruise=5.0, climb=3.0, accel=3.0, speeds=SPEEDS)
    seen = _fly(rtl, s, 120.0)
    phases = [p for p, _, _ in seen]
    assert phases[0] == "climb" and phases[-1] == "land"
    assert phases == sorted(phases, key=["climb", "return", "land"].index)  # in that order, never back
    for phase, state, sp in seen:
        if phase == "climb":
            assert sp.position[:2] == (30.0, -40.0) and -15.0 <= sp.position[2] <= -5.0
        elif phase == "return":
            assert sp.position[2] == pytest.approx(-15.0)
            assert state.distance_xy(HOME) <= 50.0 + 1e-9
        else:
            assert math.isnan(sp.position[2]) and sp.position[:2] == pytest.approx((0.0, 0.0), abs=1e-9)
    first_return = next(state for phase, state, _ in seen if phase == "return")
    assert first_return.position[2] == pytest.approx(-15.0)  # climbed all the way before turning home
    assert seen[-1][1].height < 0.1  # down at home
    assert math.hypot(*seen[-1][1].position[:2]) < 1.0


def test_rtl_from_high_returns_at_its_altitude():
    s = _state(position=(0.0, 20.0, -25.0))
    rtl = ReturnToLaunch(s, return_alt=15.0, cruise=5.0, climb=3.0, accel=3.0, speeds=SPEEDS)
    seen = _fly(rtl, s, 100.0)
    for phase, _, sp in seen:
        if phase != "land":
            assert sp.position[2] == pytest.approx(-25.0)
    assert seen[-1][0] == "land"


def test_rtl_at_home_just_lands():
    s = _state(position=(0.3, -0.2, -5.0))
    rtl = ReturnToLaunch(s, return_alt=15.0, cruise=5.0, climb=3.0, accel=3.0, speeds=SPEEDS)
    assert rtl.phase == "land"
    sp = rtl.update(s, DT)
    assert math.isnan(sp.position[2]) and sp.velocity[2] == pytest.approx(0.7)


# -- orbit --------------------------------------------------------------------------------------

def _orbit_run(orbit, s, seconds):
    out = []
    for _ in range(round(seconds / DT)):
        on = orbit.on_circle
        sp = orbit.update(s, DT)
        out.append((on, s, sp))
        s = _follow(s, sp)
    return out


def test_orbit_approaches_the_nearest_point_then_circles():
    s = _state(position=(10.0, 0.0, -3.0), yaw=2.0)
    orbit = Orbit(s, centre=(0.0, 0.0), radius=4.0, speed=1.0, altitude=-5.0, yaw_behaviour=0, accel=2.0)
    assert not orbit.on_circle
    run = _orbit_run(orbit, s, 30.0)
    approach = [sp for on, _, sp in run if not on]
    assert approach, "no approach leg"
    for sp in approach:  # a straight leg from (10, 0, -3) to (4, 0, -5)
        assert sp.position[1] == pytest.approx(0.0) and 4.0 - 1e-9 <= sp.position[0] <= 10.0
        assert _norm(sp.velocity) <= 2.0 + 1e-9  # approach speed
    assert approach[-1].position == (4.0, 0.0, -5.0)
    circling = [sp for on, _, sp in run if on]
    assert len(circling) > 100
    for sp in circling:
        assert math.hypot(*sp.position[:2]) == pytest.approx(4.0) and sp.position[2] == -5.0
        assert _norm(sp.velocity) <= 1.0 + 1e-9
    assert _norm(circling[-1].velocity) == pytest.approx(1.0)


@pytest.mark.parametrize("radius, sign", [(3.0, 1.0), (-3.0, -1.0)])
def test_orbit_radius_sign_gives_the_direction(radius, sign):
    s = _state(position=(3.0, 0.0, -5.0))
    orbit = Orbit(s, (0.0, 0.0), radius, 1.0, -5.0, 0, 2.0)
    assert orbit.on_circle and orbit.radius == 3.0  # already on it: no approach
    _, _, sp = _orbit_run(orbit, s, 2.0)[-1]
    assert sign * (sp.position[0] * sp.velocity[1] - sp.position[1] * sp.velocity[0]) > 0.0


@pytest.mark.parametrize("behaviour", [0, 1, 2, 3, 4, 9])
def test_orbit_yaw_behaviours(behaviour):
    s = _state(position=(0.0, 5.0, -5.0), yaw=0.4)
    orbit = Orbit(s, (0.0, 0.0), 5.0, 1.5, -5.0, behaviour, 2.0)
    for on, state, sp in _orbit_run(orbit, s, 5.0)[100:]:
        to_centre = math.atan2(-sp.position[1], -sp.position[0])
        travel = math.atan2(sp.velocity[1], sp.velocity[0])
        if behaviour in (OrbitYaw.FRONT_TO_CENTRE, 9):  # an unknown value faces the centre
            assert math.remainder(sp.yaw - to_centre, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
            assert sp.yawspeed == pytest.approx(1.5 / 5.0)
        elif behaviour == OrbitYaw.INITIAL_HEADING:
            assert sp.yaw == 0.4 and sp.yawspeed == 0.0
        elif behaviour == OrbitYaw.FRONT_TANGENT:
            assert math.remainder(sp.yaw - travel, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
            assert sp.yawspeed == pytest.approx(1.5 / 5.0)
        else:  # uncontrolled, RC: no heading demand
            assert math.isnan(sp.yaw)


def test_orbit_speed_change_and_turns():
    s = _state(position=(2.0, 0.0, -5.0))
    orbit = Orbit(s, (0.0, 0.0), -2.0, 1.0, -5.0, 3, 2.0, turns=1.0)
    orbit.set_speed(-2.0)  # magnitude only: the radius sign keeps the direction
    run = _orbit_run(orbit, s, 10.0)
    assert orbit.done
    assert max(_norm(sp.velocity) for _, _, sp in run) == pytest.approx(2.0)
    assert orbit.circle.travelled == pytest.approx(2.0 * math.pi, abs=0.03)
