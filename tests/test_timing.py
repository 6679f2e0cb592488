"""The callback timing registry (lola.systems.timing): what the reports' timing_us read."""

from lola.systems.timing import TIMING, timed


def test_timed_calls_record_across_clear_and_summary_skips_idle_names():
    @timed("test_timing_probe")
    def probe(x, scale=1.0):
        return x * scale

    @timed("test_timing_never_called")
    def idle():
        pass

    TIMING.clear()
    assert probe(2.0, scale=3.0) == 6.0
    probe(1.0)
    summary = TIMING.summary()
    assert summary["test_timing_probe"]["count"] == 2
    assert summary["test_timing_probe"]["max"] >= summary["test_timing_probe"]["avg"] >= 0.0
    assert "test_timing_never_called" not in summary
    TIMING.clear()  # the decorated function keeps recording after a clear
    assert "test_timing_probe" not in TIMING.summary()
    probe(1.0)
    assert TIMING.summary()["test_timing_probe"]["count"] == 1
    TIMING.clear()


def test_timed_records_a_call_that_raises():
    @timed("test_timing_raises")
    def fails():
        raise RuntimeError("boom")

    TIMING.clear()
    try:
        fails()
    except RuntimeError:
        pass
    assert TIMING.summary()["test_timing_raises"]["count"] == 1
    TIMING.clear()
