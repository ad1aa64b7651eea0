"""Frame files: built-ins load; every kind of bad file is refused with the field and the reason."""

import pytest

from mavquad.plant.frame import FRAMES_DIR, FrameError, load_frame

BASE = (FRAMES_DIR / "quad_x.toml").read_text()


def _write(tmp_path, text, name="f.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_builtin_frames_load_and_plus_inherits_from_x():
    x, plus = load_frame("quad_x"), load_frame("quad_plus")
    assert x.frame.layout == "x" and plus.frame.layout == "+"
    assert plus.body == x.body and plus.motor == x.motor
    assert "Hacker" in x.motor.model and "APC" in x.propeller.model


def test_a_frame_can_override_its_base(tmp_path):
    path = _write(tmp_path, '[frame]\nbase = "quad_x"\nname = "heavy"\nlayout = "x"\n[body]\nmass = 1.2\n'
                            'inertia = [0.0081, 0.0081, 0.0162]\narm_length = 0.29\n')
    f = load_frame(path)
    assert f.body.mass == 1.2 and f.motor == load_frame().motor


@pytest.mark.parametrize("old,new,field,reason", [
    ("mass = 0.82", "mass = 12.0", "body.mass", "less than or equal to 10"),
    ("mass = 0.82", "mass = 0.05", "body.mass", "greater than or equal to 0.1"),
    ("mass = 0.82", 'mass = "heavy"', "body.mass", "valid number"),
    ("inertia = [0.0081, 0.0081, 0.0162]", "inertia = [0.0081, -0.0081, 0.0162]", "body.inertia.1", "greater than 0"),
    ("inertia = [0.0081, 0.0081, 0.0162]", "inertia = [0.0081, 0.0081]", "body.inertia", "at least 3"),
    ("inertia = [0.0081, 0.0081, 0.0162]", "inertia = [0.001, 0.001, 0.0162]", "body", "triangle inequality"),
    ("pwm_max = 2000.0", "pwm_max = 900.0", "esc", "must exceed pwm_min"),
    ('layout = "x"', 'layout = "hexa"', "frame.layout", "'x' or '+'"),
    ("ratio = 5.0", "ratio = 0.5", "gear.ratio", "greater than or equal to 1"),
    ("cells = 3", "cells = 3.5", "battery.cells", "integer"),
    ("kv = 2775.0", "kv = nan", "motor.kv", "finite"),
    ("rate = 10.0                           # Hz", "rate = 0.0", "sensors.gps.rate", "greater than or equal"),
    ("resistance = 0.133", "resistence = 0.133", "motor.resistence", "unknown key"),
    ("resistance = 0.133", "", "motor.resistance", "missing"),
])
def test_bad_field_is_named_with_its_reason(tmp_path, old, new, field, reason):
    assert old in BASE
    path = _write(tmp_path, BASE.replace(old, new, 1))
    with pytest.raises(FrameError) as err:
        load_frame(path)
    message = str(err.value)
    assert field in message and reason in message, message
    assert str(path) in message


def test_battery_curve_must_be_consistent(tmp_path):
    path = _write(tmp_path, BASE.replace("ocv_soc = [0.00, 0.05,", "ocv_soc = [0.00, 0.04, 0.05,", 1))
    with pytest.raises(FrameError, match="ocv_soc has 22 points but ocv_volts has 21"):
        load_frame(path)


def test_not_toml_missing_file_unknown_name_and_base_cycle(tmp_path):
    with pytest.raises(FrameError, match="not valid TOML"):
        load_frame(_write(tmp_path, "[body\nmass = 1"))
    with pytest.raises(FrameError, match="not found"):
        load_frame(tmp_path / "absent.toml")
    with pytest.raises(FrameError, match="no built-in frame of that name.*quad_plus, quad_x"):
        load_frame("octo")
    a = _write(tmp_path, '[frame]\nbase = "b.toml"\n', "a.toml")
    _write(tmp_path, '[frame]\nbase = "a.toml"\n', "b.toml")
    with pytest.raises(FrameError, match="cycle"):
        load_frame(a)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(FrameError, match="cannot read|not valid TOML"):
        load_frame(binary)
