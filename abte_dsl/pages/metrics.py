"""SPEC's metrics as a reader sees them: a name in words and a unit, shared by the page and the terminal."""

from __future__ import annotations

# metrics.json key -> (name, unit); the world's distances are grid steps, its times the robots' clocks
# in simulated seconds
METRICS = {
    "coverage_pct": ("High-priority coverage", "%"),
    "tasks_accomplished": ("Tasks accomplished in time", "tasks"),
    "tasks_timed_out": ("Tasks done late", "tasks"),
    "tasks_total": ("Tasks in the scenario", "tasks"),
    "energy_mean_pct": ("Energy used, mean share of E0", "%"),
    "energy_std_pct": ("Energy used, std over robots", "%"),
    "dissipation_pct": ("Energy per task, share of E0 (ideal 5)", "%"),
    "distance": ("Distance travelled, whole team", "steps"),
    "makespan": ("Makespan (last robot's clock)", "s"),
}


def value(metrics: dict, key: str) -> str:
    """The metric's value as text: two decimals for a measure, as it is for a count."""
    v = metrics[key]
    return f"{v:.2f}" if isinstance(v, float) else str(v)
