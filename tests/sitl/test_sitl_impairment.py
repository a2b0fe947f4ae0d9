"""The emulator's link impairment: the seeded model, its CLI, and a live SITL."""

import math
import time

import numpy as np
import pytest
from sitl_harness import sitl_client

from protocol.messages import AttitudeQuaternion, Odometry, Ping
from sitl.cli import main as sitl_main
from sitl.link.impairment import REORDER_HOLD_S, Impairment, ImpairmentConfig

pytestmark = pytest.mark.timeout(60)
N = 20_000
SPACING_S = 0.001


def run(config: ImpairmentConfig, n: int = N, seed: int = 7):
    """Offer datagrams 0..n-1 every 1 ms; (index, offered_t, arrival_t) in order."""
    model: Impairment[int] = Impairment(config, seed)
    got = []
    for k in range(n + 2000):
        t = k * SPACING_S
        if k < n:
            model.offer(t, k)
        got += [(i, i * SPACING_S, t) for i in model.due(t)]
    return model, got


def binomial_tolerance(p: float, n: int) -> float:
    """Five standard deviations of a fraction of n Bernoulli(p) trials."""
    return 5 * math.sqrt(p * (1 - p) / n)


def test_loss_and_duplicates_have_their_probabilities():
    """Lost and duplicated fractions match loss and duplicate (5 sigma)."""
    model, got = run(ImpairmentConfig(loss=0.2, duplicate=0.1))
    s = model.stats
    assert s.offered == N and model.pending == 0
    assert s.lost / N == pytest.approx(0.2, abs=binomial_tolerance(0.2, N))
    kept = N - s.lost
    assert s.duplicated / kept == pytest.approx(0.1, abs=binomial_tolerance(0.1, kept))
    assert len(got) == s.delivered == kept + s.duplicated
    counts = np.bincount([i for i, _, _ in got], minlength=N)
    assert set(np.unique(counts)) == {0, 1, 2}
    assert np.sum(counts == 0) == s.lost and np.sum(counts == 2) == s.duplicated


def test_latency_with_uniform_jitter():
    """Delay = latency + U(-j, +j): its mean, spread, bounds; order then shuffles."""
    latency, jitter = 0.020, 0.005
    _, got = run(ImpairmentConfig(latency_s=latency, jitter_s=jitter), n=5000)
    delay = np.array([arrive - sent for _, sent, arrive in got])
    assert len(got) == 5000
    # arrivals are seen on the 1 ms grid of `due`, so up to 1 ms late
    assert delay.min() >= latency - jitter - 1e-9
    assert delay.max() <= latency + jitter + SPACING_S + 1e-9
    assert np.mean(delay) == pytest.approx(latency + SPACING_S / 2, abs=3e-4)
    uniform_std = math.sqrt(jitter**2 / 3 + SPACING_S**2 / 12)
    assert np.std(delay) == pytest.approx(uniform_std, rel=0.05)
    order = [i for i, _, _ in got]
    assert order != sorted(order)  # 10 ms of spread over 1 ms spacing


def test_jitter_larger_than_latency_is_clipped_at_zero():
    """Delays below zero become zero: about (j - l) / 2j of them, delivered at once."""
    _, got = run(ImpairmentConfig(latency_s=0.001, jitter_s=0.005), n=5000)
    delay = np.array([arrive - sent for _, sent, arrive in got])
    assert delay.min() == 0.0
    assert np.mean(delay == 0.0) == pytest.approx(0.4, abs=0.05)


def test_reorder_holds_a_datagram_behind_the_next():
    """reorder=1 swaps every pair; a held datagram is let go without a successor."""
    _, got = run(ImpairmentConfig(reorder=1.0), n=6)
    assert [i for i, _, _ in got] == [1, 0, 3, 2, 5, 4]
    model: Impairment[str] = Impairment(ImpairmentConfig(reorder=1.0), seed=1)
    model.offer(0.0, "alone")
    assert model.due(REORDER_HOLD_S / 2) == []
    assert model.due(REORDER_HOLD_S) == ["alone"]
    model, got = run(ImpairmentConfig(reorder=0.3))
    moved = model.stats.reordered
    assert moved / N == pytest.approx(0.3 / (1 + 0.3), rel=0.1)  # held: p/(1+p)
    order = [i for i, _, _ in got]
    assert sorted(order) == list(range(N))
    descents = sum(a > b for a, b in zip(order, order[1:], strict=False))
    assert moved - descents in (0, 1)  # the last one may wait alone


def test_outages_drop_everything_sent_or_arriving_inside_them():
    """Two windows: nothing sent or arriving inside gets through, all else does."""
    windows = ((1.0, 1.5), (3.0, 3.2))
    config = ImpairmentConfig(latency_s=0.1, outages=windows)
    _, got = run(config, n=5000)
    inside = [(a <= sent < b) or (a <= arrive < b) for a, b in windows
              for _, sent, arrive in got]  # fmt: skip
    assert not any(inside)
    sent = {i for i, _, _ in got}
    expected = {
        k for k in range(5000)
        if not any(a - 0.1 <= k * SPACING_S < b for a, b in windows)
    }  # fmt: skip
    assert sent == expected


def test_same_seed_same_link_other_seed_other_link():
    """The model is reproducible from its seed."""
    config = ImpairmentConfig(loss=0.3, jitter_s=0.003, latency_s=0.002, reorder=0.1)
    assert run(config, 2000, seed=3)[1] == run(config, 2000, seed=3)[1]
    assert run(config, 2000, seed=3)[1] != run(config, 2000, seed=4)[1]


@pytest.mark.parametrize(
    "field, value",
    [("loss", 1.0), ("loss", -0.1), ("duplicate", 1.5), ("reorder", float("nan")),
     ("latency_s", -1.0), ("jitter_s", float("inf"))],
)  # fmt: skip
def test_config_refuses_bad_values(field, value):
    """Each field names itself, its value and what was expected."""
    with pytest.raises(ValueError, match=rf"link {field} = .*: expected"):
        ImpairmentConfig(**{field: value})
    with pytest.raises(ValueError, match="outage 2.0:1.0"):
        ImpairmentConfig(outages=((2.0, 1.0),))


@pytest.mark.parametrize(
    "argv, flag, expected",
    [
        (["--loss", "1"], "--loss", "0 <= P < 1"),
        (["--loss", "x"], "--loss", "expected a number"),
        (["--duplicate", "2"], "--duplicate", "probability 0..1"),
        (["--reorder", "-0.5"], "--reorder", "probability 0..1"),
        (["--latency", "-1"], "--latency", "seconds >= 0"),
        (["--jitter", "nan"], "--jitter", "expected a number"),
        (["--outage", "5"], "--outage", "T1:T2"),
        (["--outage", "3:2"], "--outage", "0 <= T1 < T2"),
        (["--mocap-outage", "1:inf"], "--mocap-outage", "T1:T2"),
    ],
)
def test_cli_refuses_bad_fault_values(capsys, argv, flag, expected):
    """``python -m sitl`` exits 2 naming the flag, the value and what it expects."""
    with pytest.raises(SystemExit) as exc:
        sitl_main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {flag}: '{argv[1]}'" in err and expected in err


@pytest.mark.flight
def test_live_sitl_delays_its_link_and_goes_down_on_schedule():
    """--latency doubles into the PING round trip; --outage and --mocap-outage gap."""
    args = ("--latency", "0.05", "--outage", "1.5:2.0", "--mocap-outage", "0.5:1.0")
    with sitl_client(*args) as c:
        rtts = []
        for seq in range(5):
            sent = time.monotonic()
            c.send(Ping(time_usec=seq, seq=seq, target_system=0, target_component=0))
            c.wait_for(Ping, lambda r, s=seq: r.message.seq == s)
            rtts.append(time.monotonic() - sent)
        c.pump(max(0.0, 2.6 - _vehicle_t(c)))
        got = c.seen
    assert min(rtts) >= 0.095  # 2 x 50 ms (speed 1), the loop may lead by 1 ms
    assert np.median(rtts) < 0.2
    att_t = np.array([r.message.time_boot_ms for r in got
                      if isinstance(r.message, AttitudeQuaternion)]) / 1e3  # fmt: skip
    assert att_t.max() > 2.2
    # sent inside [1.5, 2.0), or sent from 1.45 on and arriving inside: lost
    assert not np.any((att_t > 1.45) & (att_t < 2.0))
    assert np.diff(att_t).max() == pytest.approx(0.57, abs=0.04)
    mocap_t = np.array([r.message.time_usec for r in got
                        if isinstance(r.message, Odometry)]) / 1e6  # fmt: skip
    assert not np.any((mocap_t >= 0.5) & (mocap_t < 1.0))
    assert np.any(mocap_t < 0.5) and np.any((mocap_t > 1.0) & (mocap_t < 1.5))


def _vehicle_t(c) -> float:
    stamps = [r.message.time_boot_ms for r in c.seen
              if isinstance(r.message, AttitudeQuaternion)]  # fmt: skip
    return max(stamps, default=0) / 1e3
