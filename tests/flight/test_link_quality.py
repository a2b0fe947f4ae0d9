"""Table 4.2 over a poor link: 20 % loss, 20 ms latency, 5 ms jitter, both ways."""

import pytest
from fly_harness import sitl_and_runner

pytestmark = [pytest.mark.flight, pytest.mark.timeout(120)]


def test_lossy_laggy_link_still_tracks_within_5_cm():
    """The mission completes with tracking RMS <= 5 cm; the loss is real."""
    impair = ("--loss", "0.2", "--latency", "0.02", "--jitter", "0.005")
    with sitl_and_runner("table_4_2", *impair) as flight:
        summary = flight.runner.run().to_json()
        stats = flight.runner.link.stats()
    assert summary["outcome"] == "completed", summary["reason"]
    assert summary["tracking_rms_m"] <= 0.05
    assert summary["final_error_m"] < 0.1
    vehicle = stats.peers[(1, 1)]
    assert 12 < vehicle.loss_percent < 28  # the SITL did drop a fifth (seq gaps)
    (line,) = [x for x in flight.log if x.startswith("loop delay")]
    rtt_ms = float(line.split("round trip ")[1].split(" ms")[0])
    assert 38 <= rtt_ms <= 120, line  # 2 x 20 ms, 5 ms jitter; softer gains
    print(f"lossy link: rms {1e3 * summary['tracking_rms_m']:.1f} mm, max "
          f"{1e3 * summary['tracking_max_m']:.1f} mm, seen loss "
          f"{vehicle.loss_percent:.1f} %")  # fmt: skip
