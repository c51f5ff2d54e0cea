"""The gap rule for pin protrusions (issue 19, item 3): a protrusion within rounding of
r0 = R_b - R_d is r0, and fmi2SetReal applies the rule of fmi2DoStep, so a master learns of a
bad value where it sets it instead of at the next step (with the instance stuck in Error).
The full-stroke closed loop through the master is tests/tests/full_stroke.rs."""
from conftest import loaded
from fmi_ctypes import ERROR, OK

R0 = 0.055 - 0.05  # 0.0049999999999999975, the rotor's r0
FULL_STROKE = 800 * (1.25e-3 * 0.031415926535897934 / 6.283185307179586)  # the pins' 800 steps


def test_the_pins_full_stroke_is_r0_to_the_rotor():
    assert FULL_STROKE > R0  # the numbers of the issue: 0.005000000000000001 > 0.0049999999999999975
    with loaded("rotor") as b:
        i = b.instance("gap")
        i.step_complete({"pin.count": 4})
        vr = [b.by_name[f"pin[{k}].protrusion"].valueReference for k in range(1, 5)]
        assert i.set("Real", vr, [FULL_STROKE] * 4) == OK, i.log
        for _ in range(10):
            assert i.do_step() == OK, i.log
        # 1e-15 m above r0 is more than rounding: refused where it is set
        i.clear()
        assert i.set("Real", vr[:1], [R0 + 1e-15]) == ERROR
        msg = i.last_message()
        assert "pin[1].protrusion" in msg and f"[0, r0 = {R0!r}]" in msg, msg
        st, got = i.get("Real", vr[:1])
        assert got == [FULL_STROKE], "a refused value must leave the input as it was"
        assert i.do_step() == OK, i.log
        # a pin beyond pin.count takes any finite value
        extra = b.by_name["pin[5].protrusion"].valueReference
        assert i.set("Real", [extra], [0.05]) == OK, i.log
        assert i.do_step() == OK, i.log
        i.free()


def test_before_initialization_the_rule_waits_for_the_parameters():
    """R_b may be set after the protrusion: the rule applies at fmi2ExitInitializationMode."""
    with loaded("rotor") as b:
        i = b.instance("gap")
        i.init({"pin[1].protrusion": 0.007, "R_b": 0.06})
        assert b.ExitInitializationMode(i.c) == OK, i.log
        i.free()
        i = b.instance("gap")
        i.init({"pin[1].protrusion": 0.007})
        assert b.ExitInitializationMode(i.c) == ERROR
        assert "pin[1].protrusion" in i.last_message(), i.log
        i.free()
