"""The files of the simulate stage, whatever the bridge: per load case ``simulation/<case>/``
(``simulation.json``, ``timeseries.npz``, figures) and ``simulation/summary.json`` over
several cases. The plate chain's and the modal bridge's stages differ in what they
simulate and in their actuator figure, not in what they write."""

from __future__ import annotations

from pathlib import Path

from ribbonopt.io.atomic import save_figure, write_bytes, write_json
from ribbonopt.stages.series import npz_bytes

__all__ = ["case_series", "write_case", "write_summary"]


def case_series(res) -> dict:
    """The time and each run's outputs, by the result's slices (``<run>_<output>``)."""
    series = {"t_s": res.runs[0].series.t_s}
    for r in res.runs:
        for k, (lo, hi) in res.slices.items():
            series[f"{r.label}_{k}"] = r.series.y[:, lo:hi]
    return series


def write_case(folder: Path, res, js: dict, series: dict, fmt, actuator_figure, say) -> dict:
    """One case's figures (``fmt`` None: none; ``actuator_figure(res)`` the bridge's own),
    time series and summary, each written atomically; the summary with its ``case``."""
    if fmt:
        from ribbonopt.report.simulation_figures import acceleration_figure, spectrum_figure

        say(f"{folder.name}: figures")
        save_figure(folder / "acceleration.png", acceleration_figure(res), fmt=fmt)
        save_figure(folder / "spectrum.png", spectrum_figure(res), fmt=fmt)
        save_figure(folder / "actuator.png", actuator_figure(res), fmt=fmt)
    write_bytes(folder / "timeseries.npz", npz_bytes(series))
    write_json(folder / "simulation.json", js)
    return {**js, "case": folder.name}


def write_summary(out_base: Path, problem_name: str, summaries: list[dict], fmt) -> None:
    """``summary.json`` (and the comfort figure) when there is more than one case."""
    if len(summaries) > 1:
        if fmt:
            from ribbonopt.report.simulation_figures import comfort_figure

            save_figure(out_base / "comfort_summary.png", comfort_figure(summaries), fmt=fmt)
        write_json(out_base / "summary.json", {"problem": problem_name, "cases": summaries})
