"""benchmarks/throughput.py's windows: the fastest calm window counts, budgets end them, in-process rounds pair."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import throughput  # noqa: E402


def windows_of(records):
    """A window() that returns the given records in turn, and the calls it got."""
    calls = []

    def window(owned_threads=None):
        calls.append(owned_threads)
        return dict(records[len(calls) - 1])
    return window, calls


def test_fastest_calm_window_counts_with_first_and_all_beside_it():
    window, calls = windows_of([{"rate": 2.0, "steal": 0.0}, {"rate": 9.0, "steal": 0.5},
                                {"rate": 5.0, "steal": 0.01}, {"rate": 3.0}])
    out = throughput.best_window(window, windows=4, budget=60.0, max_steal=0.05)
    assert len(calls) == 4
    assert out["rate"] == 5.0  # 9.0 had half the CPUs stolen: the host's, not the code's
    assert out["first_rate"] == 2.0 and out["window_rates"] == [2.0, 9.0, 5.0, 3.0]


def test_every_window_stolen_keeps_the_fastest_and_its_steal_for_a_rerun():
    window, _ = windows_of([{"rate": 2.0, "steal": 0.2}, {"rate": 4.0, "steal": 0.3}])
    out = throughput.best_window(window, windows=2, budget=60.0, max_steal=0.05)
    assert out["rate"] == 4.0 and out["steal"] == 0.3  # measure_unstolen then runs it again


def test_budget_stops_windows_after_the_first():
    window, calls = windows_of([{"rate": 1.0}] * 5)
    throughput.best_window(window, windows=5, budget=0.0)
    assert len(calls) == 1


def test_in_process_rounds_are_1_T_T_1_and_give_T_over_1():
    window, calls = windows_of([{"rate": r} for r in (10.0, 19.0, 21.0, 10.0, 9.0, 18.0, 18.0, 11.0)])
    ratios = throughput.in_process(window, threads=2, rounds=2, budget=60.0)
    assert calls == [1, 2, 2, 1, 1, 2, 2, 1]
    assert ratios == [2.0, 1.8]
