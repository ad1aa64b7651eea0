"""The ESC output path: direct PWM and DroneCAN over python-can's virtual bus.

Frames on the wire are checked with an independent listener that decodes them
with the dronecan package itself; the flight test compares two real plants.
"""

import math
import random

import can
import dronecan
import pytest
from dronecan import transport

from firmware_model.esc.dronecan_bus import RAW_COMMAND_MAX, DroneCanEscBus
from firmware_model.esc.pwm import PwmOutput
from mavquad.analysis.trim import hover_trim
from mavquad.plant.esc_node import DroneCanEscNode
from mavquad.plant.plant import Plant

RawCommand = dronecan.uavcan.equipment.esc.RawCommand
Status = dronecan.uavcan.equipment.esc.Status
NodeStatus = dronecan.uavcan.protocol.NodeStatus

DT = 0.002  # s, the flight controller's output period (500 Hz)
STEP_US = 1000.0 / RAW_COMMAND_MAX  # one RawCommand step over quad_x's 1000..2000 us


class Listener:
    """A third device on the bus: collects and decodes every transfer with dronecan's own code."""

    def __init__(self, channel):
        self.bus = can.Bus(interface="virtual", channel=channel)
        self._reassembly = transport.TransferManager()

    def transfers(self):
        """[(Transfer, number of frames)] received since the last call."""
        out = []
        while (msg := self.bus.recv(timeout=0)) is not None:
            assert msg.is_extended_id and len(msg.data) <= 8
            frames = self._reassembly.receive_frame(transport.Frame(msg.arbitration_id, msg.data))
            if frames:
                t = transport.Transfer()
                t.from_frames(frames)
                out.append((t, len(frames)))
        return out

    def inject(self, payload, source_node_id, transfer_id=0, priority=16):
        t = transport.Transfer(transfer_id=transfer_id, source_node_id=source_node_id,
                               payload=payload, transfer_priority=priority)
        frames = t.to_frames()
        for f in frames:
            self.bus.send(can.Message(arbitration_id=f.message_id, is_extended_id=True, data=f.bytes))
        return frames

    def close(self):
        self.bus.shutdown()


@pytest.fixture(scope="module")
def hover(frame):
    return hover_trim(frame)


def hovering_plant(frame, hover):
    return Plant(frame, position=(0.0, 0.0, -10.0), rotor_speed=hover.rotor_speed)


@pytest.fixture
def link(frame):
    fc = DroneCanEscBus(4, frame.esc.pwm_min, frame.esc.pwm_max)
    node = DroneCanEscNode(frame, fc.channel)
    listener = Listener(fc.channel)
    yield fc, node, listener
    for device in (fc, node, listener):
        device.close()


def messages(transfers, kind):
    return [t for t, _ in transfers if dronecan.get_dronecan_data_type(t.payload) is kind]


def test_raw_command_is_a_dronecan_broadcast(link, frame, hover):
    fc, node, listener = link
    plant = hovering_plant(frame, hover)
    fc.write((1000.0, 1500.0, 2000.0, 1250.0), armed=True)
    (command, n_frames), = listener.transfers()
    assert n_frames == 1  # 4 x 14 bits with the tail array optimisation fit one frame
    assert dronecan.get_dronecan_data_type(command.payload) is RawCommand
    assert command.source_node_id == 1 and command.transfer_priority == 0
    assert list(command.payload.cmd) == [0, 4096, 8191, 2048]  # 4095.5 rounds up; 2047.75 up
    node.poll(0.0, plant)
    assert node.pulses()[0] == 1000.0 and node.pulses()[2] == 2000.0
    assert node.pulses()[1] == pytest.approx(1500.0, abs=STEP_US)


def test_status_round_trip_through_dsdl(link, frame, hover):
    fc, node, listener = link
    plant = hovering_plant(frame, hover)
    fc.write((hover.pwm,) * 4, armed=True)
    listener.transfers()
    node.poll(0.0, plant)
    received = listener.transfers()
    statuses = [(t, n) for t, n in received if dronecan.get_dronecan_data_type(t.payload) is Status]
    assert [t.payload.esc_index for t, _ in statuses] == [0, 1, 2, 3]
    assert [t.source_node_id for t, _ in statuses] == [10, 11, 12, 13]
    assert all(n == 3 for _, n in statuses)  # 110 bits + transfer CRC: a multi-frame transfer
    assert sorted(t.source_node_id for t in messages(received, NodeStatus)) == [10, 11, 12, 13]
    fc.poll(0.0)
    telemetry = fc.telemetry()
    assert [t.esc_index for t in telemetry] == [0, 1, 2, 3]
    for t, (wire, _) in zip(telemetry, statuses):
        assert t.rpm == wire.payload.rpm
        assert t.voltage == wire.payload.voltage and t.current == wire.payload.current
        assert t.temperature == pytest.approx(wire.payload.temperature - 273.15)


def test_pwm_survives_raw_command_within_one_step(link, frame, hover):
    fc, node, _ = link
    plant = hovering_plant(frame, hover)
    rng = random.Random(7)
    for i in range(500):
        pwm = tuple(rng.uniform(990.0, 2010.0) for _ in range(4))
        fc.write(pwm, armed=True)
        node.poll(i * DT, plant)
        for asked, got in zip(pwm, node.pulses()):
            assert abs(min(max(asked, 1000.0), 2000.0) - got) <= STEP_US + 1e-9


def test_carried_rounding_error_makes_the_mean_exact(link, frame, hover):
    """A constant command between two steps alternates between them so that its mean is exact;
    saturation does not wind the carried error up."""
    fc, node, _ = link
    plant = hovering_plant(frame, hover)
    pulses = []
    for i in range(1000):
        fc.write((hover.pwm, 2100.0, 900.0, hover.pwm), armed=True)
        node.poll(i * DT, plant)
        pulses.append(node.pulses())
    hover_pulses = [p[0] for p in pulses]
    assert len(set(hover_pulses)) == 2
    assert all(abs(p - hover.pwm) <= STEP_US for p in hover_pulses)
    assert sum(hover_pulses) / len(hover_pulses) == pytest.approx(hover.pwm, abs=0.01 * STEP_US)
    assert {p[1] for p in pulses} == {2000.0} and {p[2] for p in pulses} == {1000.0}
    fc.write((hover.pwm,) * 4, armed=True)
    node.poll(1000 * DT, plant)
    assert all(abs(p - hover.pwm) <= STEP_US for p in node.pulses())
    fc.write((math.nan, math.inf, hover.pwm, hover.pwm), armed=True)
    node.poll(1001 * DT, plant)
    assert node.pulses()[:2] == (1000.0, 1000.0)


def test_disarmed_stops_every_motor(link, frame, hover):
    fc, node, listener = link
    plant = hovering_plant(frame, hover)
    fc.write((hover.pwm,) * 4, armed=True)
    node.poll(0.0, plant)
    assert all(p > 1400.0 for p in node.pulses())
    listener.transfers()
    fc.write((hover.pwm,) * 4, armed=False)
    (command, _), = listener.transfers()
    assert list(command.payload.cmd) == [0, 0, 0, 0]  # PX4: the UAVCAN disarmed value, per motor
    node.poll(DT, plant)
    assert node.pulses() == (1000.0,) * 4
    plant.set_pwm(node.pulses())
    assert list(plant.duty) == [0.0] * 4
    # Older PX4 sent an empty array when disarmed; a short array stops the ESCs it leaves out.
    fc.write((hover.pwm,) * 4, armed=True)
    node.poll(2 * DT, plant)
    listener.inject(RawCommand(cmd=[]), source_node_id=1)
    node.poll(3 * DT, plant)
    assert node.pulses() == (1000.0,) * 4
    listener.inject(RawCommand(cmd=[4096, 4096]), source_node_id=1, transfer_id=1)
    node.poll(4 * DT, plant)
    assert node.pulses()[2:] == (1000.0, 1000.0) and node.pulses()[0] > 1499.0
    listener.inject(RawCommand(cmd=[-4000, 4096, 4096, 4096]), source_node_id=1, transfer_id=2)
    node.poll(5 * DT, plant)
    assert node.pulses()[0] == 1000.0  # no reverse on this ESC: negative clamps to stop

    pwm = PwmOutput(4)
    pwm.write((hover.pwm,) * 4, armed=True)
    assert pwm.pulses() == (hover.pwm,) * 4
    pwm.write((hover.pwm,) * 4, armed=False)
    assert pwm.pulses() == (900.0,) * 4
    assert pwm.telemetry() == ()


def test_status_carries_the_plant_truth(link, frame, hover):
    fc, node, listener = link
    plant = hovering_plant(frame, hover)
    pwm = (hover.pwm + 30.0, hover.pwm - 20.0, hover.pwm + 10.0, hover.pwm)
    for i in range(250):  # 0.5 s: the rotors settle apart
        fc.write(pwm, armed=True)
        node.poll(i * DT, plant)
        plant.set_pwm(node.pulses())
        plant.step(2)
        fc.poll(i * DT)
    counts = {}
    for t in messages(listener.transfers(), Status):
        counts[t.payload.esc_index] = counts.get(t.payload.esc_index, 0) + 1
    assert counts == {0: 25, 1: 25, 2: 25, 3: 25}  # 50 Hz over 0.5 s
    now = 250 * DT  # a status is due: compare it with the truth it was made from
    node.poll(now, plant)
    fc.poll(now)
    truth = plant.truth()
    telemetry = fc.telemetry()
    assert len(telemetry) == 4
    speeds = set()
    for k, t in enumerate(telemetry):
        assert t.time == now and t.esc_index == k and t.error_count == 0
        assert t.rpm == round(truth.motor_speed[k] * 60.0 / (2.0 * math.pi))
        assert t.voltage == pytest.approx(truth.battery_voltage, rel=1e-3)  # float16 on the wire
        assert t.current == pytest.approx(plant.duty[k] * truth.motor_current[k], rel=1e-3)
        assert t.temperature == pytest.approx(25.0, abs=0.25)
        speeds.add(t.rpm)
    assert len(speeds) == 4 and min(speeds) > 10_000  # motor shaft, 5:1 above the propeller


def test_heartbeats_from_both_sides(link, frame, hover):
    fc, node, listener = link
    plant = hovering_plant(frame, hover)
    for i in range(1001):  # 0 .. 2 s
        node.poll(i * DT, plant)
        fc.poll(i * DT)
    beats = {}
    for t in messages(listener.transfers(), NodeStatus):
        beats.setdefault(t.source_node_id, []).append(t.payload.uptime_sec)
    assert beats == {n: [0, 1, 2] for n in (1, 10, 11, 12, 13)}


def test_garbage_on_the_bus_is_ignored(link, frame, hover):
    fc, node, listener = link
    plant = hovering_plant(frame, hover)
    fc.write((1600.0,) * 4, armed=True)
    node.poll(0.0, plant)
    node.poll(0.02, plant)
    fc.poll(0.02)
    pulses, telemetry = node.pulses(), fc.telemetry()
    assert len(telemetry) == 4

    rng = random.Random(3)
    bus = listener.bus
    for _ in range(3000):
        extended = rng.random() < 0.8
        can_id = rng.getrandbits(29 if extended else 11)
        if extended and (can_id >> 8) & 0xFFFF in (1030, 1034):
            can_id ^= 0x100  # targeted garbage for these types comes below
        bus.send(can.Message(arbitration_id=can_id, is_extended_id=extended,
                             data=rng.randbytes(rng.randint(0, 8))))
    bus.send(can.Message(arbitration_id=0x40601, is_extended_id=True, is_remote_frame=True, dlc=8))
    bus.send(can.Message(arbitration_id=0x40601, is_extended_id=True, is_error_frame=True))
    bus.send(can.Message(arbitration_id=0x40601, is_extended_id=True, data=b""))
    # RawCommand: a start frame whose continuation has the toggle bit wrong; a start that never ends.
    bus.send(can.Message(arbitration_id=0x40605, is_extended_id=True, data=b"\x00\x00\x00\x00\x00\x00\x00\x83"))
    bus.send(can.Message(arbitration_id=0x40605, is_extended_id=True, data=b"\x00\x00\x43"))
    bus.send(can.Message(arbitration_id=0x40606, is_extended_id=True, data=b"\x00\x00\x00\x00\x00\x00\x00\x84"))
    # Status: a two-frame transfer too short for its CRC, a corrupted CRC, a truncated single
    # frame, an orphan continuation frame, an ESC index beyond the 4.
    bus.send(can.Message(arbitration_id=0x10040a1e, is_extended_id=True, data=b"\x80"))
    bus.send(can.Message(arbitration_id=0x10040a1e, is_extended_id=True, data=b"\x60"))
    good = Status(voltage=1.0, current=99.0, temperature=300.0, rpm=7, esc_index=1)
    frames = transport.Transfer(transfer_id=5, source_node_id=30, payload=good, transfer_priority=16).to_frames()
    for i, f in enumerate(frames):
        data = bytearray(f.bytes)
        if i == 0:
            data[0] ^= 0xFF
        bus.send(can.Message(arbitration_id=f.message_id, is_extended_id=True, data=data))
    bus.send(can.Message(arbitration_id=frames[0].message_id, is_extended_id=True, data=b"\x01\x02\xc6"))
    bus.send(can.Message(arbitration_id=frames[0].message_id, is_extended_id=True, data=frames[1].bytes))
    listener.inject(Status(voltage=1.0, current=99.0, temperature=300.0, rpm=7, esc_index=9), source_node_id=30)

    node.poll(0.022, plant)
    fc.poll(0.022)
    assert node.pulses() == pulses
    assert fc.telemetry()[:4] == telemetry and len(fc.telemetry()) == 4
    fc.write((1400.0,) * 4, armed=True)  # the link still works
    node.poll(0.04, plant)
    fc.poll(0.04)
    assert all(p == pytest.approx(1400.0, abs=STEP_US) for p in node.pulses())
    assert all(t.time == 0.04 for t in fc.telemetry())


def test_channels_do_not_cross_talk(frame, hover):
    fc_a = DroneCanEscBus(4, 1000.0, 2000.0)
    fc_b = DroneCanEscBus(4, 1000.0, 2000.0)
    assert fc_a.channel != fc_b.channel
    node_a, node_b = DroneCanEscNode(frame, fc_a.channel), DroneCanEscNode(frame, fc_b.channel)
    plant = hovering_plant(frame, hover)
    try:
        fc_a.write((1200.0,) * 4, armed=True)
        fc_b.write((1800.0,) * 4, armed=True)
        node_a.poll(0.0, plant)
        node_b.poll(0.0, plant)
        assert all(p == pytest.approx(1200.0, abs=STEP_US) for p in node_a.pulses())
        assert all(p == pytest.approx(1800.0, abs=STEP_US) for p in node_b.pulses())
        node_b.close()
        fc_a.poll(0.0)
        fc_b.poll(0.0)
        assert len(fc_a.telemetry()) == 4
        fc_b.write((1800.0,) * 4, armed=False)
        node_a.poll(0.02, plant)
        assert all(p == pytest.approx(1200.0, abs=STEP_US) for p in node_a.pulses())
    finally:
        for device in (fc_a, fc_b, node_a):
            device.close()
    with pytest.raises(ValueError):
        DroneCanEscBus(4, 1000.0, 2000.0, interface="socketcan")


def test_open_loop_flight_is_the_same_over_pwm_and_can(frame, hover):
    """Same PWM sequence, 5 s open loop: one plant on PWM wires, one behind DroneCAN."""
    plant_pwm, plant_can = hovering_plant(frame, hover), hovering_plant(frame, hover)
    pwm = PwmOutput(4)
    fc = DroneCanEscBus(4, frame.esc.pwm_min, frame.esc.pwm_max)
    node = DroneCanEscNode(frame, fc.channel)
    freqs = (1.1, 1.7, 2.3, 2.9)  # Hz
    worst = 0.0
    try:
        for i in range(2500):
            now = i * DT
            command = tuple(hover.pwm + 5.0 * math.sin(2.0 * math.pi * f * now + k) for k, f in enumerate(freqs))
            pwm.write(command, armed=True)
            plant_pwm.set_pwm(pwm.pulses())
            plant_pwm.step(2)
            fc.write(command, armed=True)
            node.poll(now, plant_can)
            plant_can.set_pwm(node.pulses())
            plant_can.step(2)
            fc.poll(now)
            worst = max(worst, math.dist(plant_pwm.kinematics()[0], plant_can.kinematics()[0]))
        assert worst < 0.01
        moved = math.dist(plant_pwm.kinematics()[0], (0.0, 0.0, -10.0))
        assert moved > 1.0  # the sinusoids really flew it somewhere, open loop
        assert len(fc.telemetry()) == 4 and pwm.telemetry() == ()
    finally:
        fc.close()
        node.close()
