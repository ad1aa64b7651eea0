"""Mission storage: verbatim items, validation with the right MAV_MISSION_RESULT, all-or-nothing
replacement, plan ids, the current item."""

import math

import pytest
from pymavlink.dialects.v20 import common as mav

from firmware_model.navigator.mission import (
    MissionError,
    MissionItem,
    MissionStore,
    MissionType,
    validate,
)

REL = mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
LAT, LON = 473977420, 85455940  # degE7


def _wp(seq, north=0, east=0, z=10.0, **kw):
    return MissionItem(seq, REL, mav.MAV_CMD_NAV_WAYPOINT, x=LAT + north, y=LON + east, z=z, **kw)


def _plan(n=3):
    return [_wp(i, north=1000 * i, param1=float(i), param2=1.5, param4=math.nan, current=int(i == 0))
            for i in range(n)]


def _error(items, mission_type=MissionType.MISSION) -> MissionError:
    with pytest.raises(MissionError) as info:
        validate(items, mission_type)
    return info.value


def test_items_are_stored_verbatim():
    store = MissionStore()
    items = _plan() + [
        MissionItem(3, mav.MAV_FRAME_MISSION, mav.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=3.5, param3=-1),
        MissionItem(4, mav.MAV_FRAME_GLOBAL_INT, mav.MAV_CMD_NAV_LOITER_TURNS, autocontinue=0, param1=2,
                    param3=-4.0, x=-LAT, y=-LON, z=512.25),
        MissionItem(5, mav.MAV_FRAME_MISSION, mav.MAV_CMD_IMAGE_START_CAPTURE, param3=1, param4=math.nan),
        MissionItem(6, mav.MAV_FRAME_MISSION, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH),
    ]
    store.replace(MissionType.MISSION, items)
    stored = store.mission.items
    assert len(stored) == len(items)
    for a, b in zip(items, stored):
        for name in ("seq", "frame", "command", "current", "autocontinue", "x", "y", "z", "mission_type"):
            assert getattr(a, name) == getattr(b, name), name
        for name in ("param1", "param2", "param3", "param4"):  # NaN stays NaN
            x, y = getattr(a, name), getattr(b, name)
            assert x == y or (math.isnan(x) and math.isnan(y)), name


def test_items_take_the_plan_type():
    store = MissionStore()
    rally = [MissionItem(0, REL, mav.MAV_CMD_NAV_RALLY_POINT, x=LAT, y=LON, z=20.0)]
    store.replace(MissionType.RALLY, rally)
    assert store.rally.items[0].mission_type == MissionType.RALLY
    assert store.mission.items == () and store.fence.items == ()


def test_item_position_helpers():
    item = _wp(0, z=12.0)
    assert item.lat == pytest.approx(47.397742) and item.lon == pytest.approx(8.545594)
    assert item.has_position and item.altitude_amsl(488.0) == 500.0
    amsl = MissionItem(0, mav.MAV_FRAME_GLOBAL_INT, mav.MAV_CMD_NAV_WAYPOINT, x=LAT, y=LON, z=510.0)
    assert amsl.altitude_amsl(488.0) == 510.0
    assert not MissionItem(0, REL, mav.MAV_CMD_NAV_WAYPOINT, z=5.0).has_position  # 0, 0: "here"
    assert not MissionItem(0, mav.MAV_FRAME_MISSION, mav.MAV_CMD_NAV_WAYPOINT, x=LAT, y=LON).has_position


# -- validation ---------------------------------------------------------------------------------

def test_a_good_plan_validates():
    validate(_plan(), MissionType.MISSION)
    validate([], MissionType.MISSION)


@pytest.mark.parametrize("seqs", [[1, 2, 3], [0, 2, 3], [0, 1, 1], [0, 0, 1]])
def test_bad_sequence_numbers(seqs):
    items = [_wp(s) for s in seqs]
    assert _error(items).result == mav.MAV_MISSION_INVALID_SEQUENCE


@pytest.mark.parametrize("command", [mav.MAV_CMD_NAV_VTOL_TAKEOFF, mav.MAV_CMD_DO_PARACHUTE,
                                     mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, mav.MAV_CMD_NAV_RALLY_POINT, 31000])
def test_unsupported_command_in_a_mission(command):
    items = _plan(2) + [MissionItem(2, REL, command, x=LAT, y=LON)]
    error = _error(items)
    assert error.result == mav.MAV_MISSION_UNSUPPORTED and "item 2" in str(error)


def test_commands_belong_to_their_plan_type():
    assert _error(_plan(1), MissionType.FENCE).result == mav.MAV_MISSION_UNSUPPORTED
    assert _error(_plan(1), MissionType.RALLY).result == mav.MAV_MISSION_UNSUPPORTED
    validate([MissionItem(0, REL, mav.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, param1=50, x=LAT, y=LON)],
             MissionType.FENCE)


@pytest.mark.parametrize("frame", [mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_FRD, mav.MAV_FRAME_LOCAL_OFFSET_NED,
                                   mav.MAV_FRAME_BODY_OFFSET_NED])
@pytest.mark.parametrize("command", [mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_TAKEOFF,
                                     mav.MAV_CMD_NAV_LOITER_TIME])
def test_position_items_need_a_global_or_mission_frame(frame, command):
    items = [MissionItem(0, frame, command, x=10, y=20, z=-5.0)]
    assert _error(items).result == mav.MAV_MISSION_UNSUPPORTED_FRAME


def test_frameless_items_accept_any_frame():
    validate([MissionItem(0, mav.MAV_FRAME_LOCAL_NED, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH),
              MissionItem(1, mav.MAV_FRAME_LOCAL_NED, mav.MAV_CMD_NAV_DELAY, param1=5),
              MissionItem(2, mav.MAV_FRAME_BODY_FRD, mav.MAV_CMD_DO_CHANGE_SPEED, param2=3),
              MissionItem(3, mav.MAV_FRAME_MISSION, mav.MAV_CMD_NAV_LAND)], MissionType.MISSION)


@pytest.mark.parametrize("x, y, result", [
    (900_000_001, LON, mav.MAV_MISSION_INVALID_PARAM5_X), (-910_000_000, LON, mav.MAV_MISSION_INVALID_PARAM5_X),
    (LAT, 1_800_000_001, mav.MAV_MISSION_INVALID_PARAM6_Y), (LAT, -1_850_000_000, mav.MAV_MISSION_INVALID_PARAM6_Y),
])
def test_latitude_and_longitude_out_of_range(x, y, result):
    items = [MissionItem(0, REL, mav.MAV_CMD_NAV_WAYPOINT, x=x, y=y, z=10.0)]
    assert _error(items).result == result


def test_latitude_and_longitude_at_the_limits_are_fine():
    validate([MissionItem(0, REL, mav.MAV_CMD_NAV_WAYPOINT, x=900_000_000, y=-1_800_000_000, z=10.0)],
             MissionType.MISSION)


@pytest.mark.parametrize("name", ["param1", "param2", "param3", "param4", "z"])
def test_infinite_values_are_invalid(name):
    items = [MissionItem(0, REL, mav.MAV_CMD_NAV_WAYPOINT, x=LAT, y=LON, **{name: math.inf})]
    error = _error(items)
    assert error.result == mav.MAV_MISSION_INVALID and name in str(error)


@pytest.mark.parametrize("target", [-1.0, 3.0, 10.0, math.nan])
def test_do_jump_target_must_be_an_item(target):
    items = _plan(2) + [MissionItem(2, mav.MAV_FRAME_MISSION, mav.MAV_CMD_DO_JUMP, param1=target, param2=1)]
    assert _error(items).result == mav.MAV_MISSION_INVALID_PARAM1


def test_do_jump_to_an_item_validates():
    validate(_plan(2) + [MissionItem(2, mav.MAV_FRAME_MISSION, mav.MAV_CMD_DO_JUMP, param1=0, param2=3)],
             MissionType.MISSION)


# -- replacement --------------------------------------------------------------------------------

def test_plan_id_changes_with_every_accepted_upload():
    store = MissionStore()
    ids = [store.mission.plan_id]
    for n in (3, 3, 1, 0):
        ids.append(store.replace(MissionType.MISSION, _plan(n)))
        assert store.mission.plan_id == ids[-1]
    assert len(set(ids)) == len(ids)  # the same plan uploaded again is a new upload
    assert store.fence.plan_id == 0 and store.rally.plan_id == 0  # each type has its own


def test_plan_id_wraps_without_becoming_zero():
    store = MissionStore()
    store.mission.plan_id = 0xFFFFFFFF
    assert store.replace(MissionType.MISSION, _plan(1)) == 1


@pytest.mark.parametrize("bad", [
    [_wp(0), _wp(2)],  # sequence
    [_wp(0), MissionItem(1, REL, mav.MAV_CMD_DO_PARACHUTE)],  # command
    [_wp(0), MissionItem(1, mav.MAV_FRAME_LOCAL_NED, mav.MAV_CMD_NAV_WAYPOINT)],  # frame
    [_wp(0), MissionItem(1, REL, mav.MAV_CMD_NAV_WAYPOINT, x=950_000_000, y=LON)],  # latitude
    [_wp(0), MissionItem(1, mav.MAV_FRAME_MISSION, mav.MAV_CMD_DO_JUMP, param1=7)],  # jump target
])
def test_a_refused_upload_keeps_the_old_plan_and_its_id(bad):
    store = MissionStore()
    good = _plan(3)
    plan_id = store.replace(MissionType.MISSION, good)
    store.set_current(2)
    before = store.mission.items
    with pytest.raises(MissionError):
        store.replace(MissionType.MISSION, bad)
    assert store.mission.items is before and store.mission.plan_id == plan_id and store.mission.current == 2


def test_replacing_resets_the_current_item():
    store = MissionStore()
    store.replace(MissionType.MISSION, _plan(3))
    assert store.set_current(2)
    store.replace(MissionType.MISSION, _plan(3))
    assert store.mission.current == 0


def test_clear_empties_the_plan_with_a_new_id():
    store = MissionStore()
    first = store.replace(MissionType.MISSION, _plan(3))
    store.clear(MissionType.MISSION)
    assert store.mission.items == () and store.mission.plan_id != first


@pytest.mark.parametrize("seq, ok", [(-1, False), (0, True), (2, True), (3, False), (100, False)])
def test_set_current_bounds(seq, ok):
    store = MissionStore()
    store.replace(MissionType.MISSION, _plan(3))
    store.set_current(1)
    assert store.set_current(seq) is ok
    assert store.mission.current == (seq if ok else 1)


def test_set_current_on_an_empty_mission():
    store = MissionStore()
    assert not store.set_current(0)
