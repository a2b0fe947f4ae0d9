"""Arming, modes and the offboard-loss failsafe of the emulator."""

from protocol.enums import MavResult
from sitl.px4.state_machine import FailsafeConfig, Mode, StateMachine


def arm_result(sm: StateMachine, now: float, landed: bool, blocked: str = ""):
    """The MAV_RESULT of an unforced arming request."""
    return sm.request_arm(now, landed=landed, blocked=blocked, force=False).result


def armed_in_offboard(now: float = 0.0) -> StateMachine:
    sm = StateMachine()
    sm.on_setpoint(now)
    assert sm.request_mode(now, Mode.OFFBOARD).result is MavResult.ACCEPTED
    assert arm_result(sm, now, landed=True) is MavResult.ACCEPTED
    return sm


def test_offboard_refused_without_setpoints_and_accepted_with_them():
    """No stream: TEMPORARILY_REJECTED with a reason; a fresh setpoint: ACCEPTED."""
    sm = StateMachine()
    verdict = sm.request_mode(1.0, Mode.OFFBOARD)
    assert verdict.result is MavResult.TEMPORARILY_REJECTED
    assert "not available" in verdict.reason
    sm.on_setpoint(1.0)
    assert sm.request_mode(1.2, Mode.OFFBOARD).result is MavResult.ACCEPTED
    assert sm.mode is Mode.OFFBOARD
    sm.on_setpoint(0.0)  # a stale stream does not count
    sm2 = StateMachine()
    sm2.on_setpoint(0.0)
    verdict = sm2.request_mode(0.41, Mode.OFFBOARD)
    assert verdict.result is MavResult.TEMPORARILY_REJECTED


def test_offboard_loss_switches_to_land_after_the_timeout():
    """The failsafe fires once the newest setpoint is older than COM_OF_LOSS_T."""
    sm = armed_in_offboard()
    sm.update(0.4, landed=False)
    assert sm.mode is Mode.OFFBOARD
    sm.update(0.401, landed=False)
    assert sm.mode is Mode.LAND
    assert "lost" in sm.failsafe
    assert any("failsafe" in e for e in sm.take_events())


def test_land_disarms_after_touchdown():
    """In LAND the vehicle disarms COM_DISARM_LAND after it is on the ground."""
    sm = armed_in_offboard()
    sm.update(0.2, landed=False)
    sm.update(1.0, landed=False)  # failsafe -> LAND
    sm.update(3.0, landed=True)
    assert sm.armed
    sm.update(4.99, landed=True)
    assert sm.armed
    sm.update(5.0, landed=True)
    assert not sm.armed and sm.mode is Mode.HOLD


def test_arming_rules():
    """Arming refused in the air, when blocked, and in OFFBOARD without stream."""
    sm = StateMachine()
    assert arm_result(sm, 0, landed=False) is MavResult.DENIED
    assert arm_result(sm, 0, landed=True, blocked="crashed") is MavResult.DENIED
    assert arm_result(sm, 0, landed=True) is MavResult.ACCEPTED
    assert sm.request_disarm(1, landed=False, force=False).result is MavResult.DENIED
    assert sm.request_disarm(1, landed=False, force=True).result is MavResult.ACCEPTED
    sm.on_setpoint(2.0)
    sm.request_mode(2.0, Mode.OFFBOARD)
    assert arm_result(sm, 3.0, landed=True) is MavResult.TEMPORARILY_REJECTED


def test_preflight_auto_disarm():
    """Armed on the ground without taking off: disarmed after COM_DISARM_PRFLT."""
    sm = StateMachine(FailsafeConfig(disarm_preflight_s=10.0))
    sm.request_arm(0.0, landed=True, blocked="", force=False)
    sm.update(9.9, landed=True)
    assert sm.armed
    sm.update(10.0, landed=True)
    assert not sm.armed


def test_unsupported_mode():
    """A mode the emulator does not implement is UNSUPPORTED, not accepted."""
    assert StateMachine().request_mode(0, None).result is MavResult.UNSUPPORTED
