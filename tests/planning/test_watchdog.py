import math

import pytest

from recast_policy.planning import MPCConfig, PlanStatus, Watchdog


def test_fresh_inputs_pass():
    wd = Watchdog.from_config(MPCConfig())
    r = wd.check(10.0, 9.6, 9.8)
    assert r.ok and r.status == PlanStatus.GO
    assert r.frame_age == pytest.approx(0.4) and r.odom_age == pytest.approx(0.2)
    assert wd.check(10.0, 9.5, 9.7).ok  # exactly at the limits is still fresh


def test_stale_frame_stops():
    r = Watchdog(0.5, 0.3).check(10.0, 9.4, 10.0)
    assert not r.ok and r.status == PlanStatus.STOP_STALE_FRAME and r.frame_age == pytest.approx(0.6)


def test_stale_odometry_stops_first():
    r = Watchdog(0.5, 0.3).check(10.0, 9.0, 9.6)
    assert not r.ok and r.status == PlanStatus.STOP_STALE_ODOMETRY


@pytest.mark.parametrize(
    ("frame", "odom", "status"),
    [
        (None, 10.0, PlanStatus.STOP_STALE_FRAME),
        (10.0, None, PlanStatus.STOP_STALE_ODOMETRY),
        (10.5, 10.0, PlanStatus.STOP_STALE_FRAME),  # a stamp from the future: clock fault
        (10.0, math.nan, PlanStatus.STOP_STALE_ODOMETRY),
    ],
)
def test_missing_or_broken_stamps_stop(frame, odom, status):
    r = Watchdog().check(10.0, frame, odom)
    assert not r.ok and r.status == status and not r.status.moves


def test_env_step_limits():
    # in simulation stamps are env steps * 0.1 s: 3 steps of odometry lag is the limit
    wd = Watchdog(max_frame_age=0.5, max_odom_age=0.3)
    assert wd.check(12 * 0.1, 7 * 0.1, 9 * 0.1).ok
    assert not wd.check(13 * 0.1, 7 * 0.1, 9 * 0.1).ok


def test_bad_arguments():
    with pytest.raises(ValueError, match="limits"):
        Watchdog(0.0, 0.3)
    with pytest.raises(ValueError, match="now"):
        Watchdog().check(math.inf, 0.0, 0.0)
