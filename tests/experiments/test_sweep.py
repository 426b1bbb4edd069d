"""gridnav sweep: a tiny spec through the CLI with 2 workers, resume, the tables, the statistics against
scipy's Wilson interval, the plot, and bad specs."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
import yaml
from PIL import Image
from scipy.stats import binomtest

from gridnav_bullet.analysis.headline_plot import plot_headline
from gridnav_bullet.analysis.sweep_stats import summarize, wilson_interval
from gridnav_bullet.cli import main
from gridnav_bullet.errors import BadInput
from gridnav_bullet.experiments.spec import expand, load_spec, spec_from_dict
from gridnav_bullet.experiments.sweep import run_sweep

REPO = Path(__file__).resolve().parents[2]
CLEAN = {"prior.noise.prob_sigma": 0.0, "prior.noise.speckles": 0.0, "prior.noise.holes": 0.0}
TINY = {
    "name": "tiny",
    "scenes": ["scene1"],
    "seeds": [0],
    "set": {"stack": "baseline", "localizer.type": "noisy", **CLEAN},
    "grid": {"localizer.level": [0.0, 0.02]},
}


def _write(tmp: Path, doc: object, name: str = "spec.yaml") -> Path:
    p = tmp / name
    p.write_text(yaml.safe_dump(doc) if not isinstance(doc, str) else doc)
    return p


@pytest.fixture(scope="module")
def tiny_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The tiny spec (2 runs) run through the CLI with 2 workers."""
    tmp = tmp_path_factory.mktemp("sweep")
    spec = _write(tmp, TINY)
    out = tmp / "out"
    assert main(["sweep", str(spec), "-o", str(out), "--workers", "2"]) == 0
    return spec, out


def test_tiny_sweep_writes_one_log_and_result_per_run_and_the_tables(tiny_sweep) -> None:
    spec, out = tiny_sweep
    ids = {"scene1-localizer.level=0.0-seed0", "scene1-localizer.level=0.02-seed0"}
    assert {p.stem for p in (out / "runs").glob("*.json")} == ids
    assert {p.stem for p in (out / "logs").glob("*.mcap")} == ids
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["run_id"] for r in rows} == ids
    for r in rows:
        stored = json.loads((out / "runs" / f"{r['run_id']}.json").read_text())
        assert r["outcome"] == stored["outcome"] == "reached", stored
        assert float(r["path_length"]) == pytest.approx(stored["path_length"]) and stored["path_length"] > 5
        assert int(r["contacts"]) == 0 and float(r["min_clearance"]) > 0
        assert (out / r["log"]).is_file()
        assert r["arrived"] == "true" and float(r["goal_distance"]) <= float(r["goal_tolerance"]) == 0.3
    levels = sorted(float(r["localizer.level"]) for r in rows)
    assert levels == [0.0, 0.02]
    err = {float(r["localizer.level"]): float(r["loc_error_mean"]) for r in rows}
    assert err[0.0] < 1e-9 < err[0.02]  # the grid value reached the localizer
    md = (out / "results.md").read_text()
    assert "| localizer.level | n | success | 95% CI (Wilson) |" in md
    assert "| 0 | 1 | 100% (1/1) | 21-100% |" in md


def test_resume_skips_finished_runs_and_reruns_missing_ones(tiny_sweep, capsys) -> None:
    spec, out = tiny_sweep
    with pytest.raises(BadInput, match="--resume"):
        run_sweep(load_spec(spec), out)
    before = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    report = run_sweep(load_spec(spec), out, resume=True)
    assert (report.total, report.executed, report.skipped) == (2, 0, 2)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")} == before
    victim = out / "runs" / "scene1-localizer.level=0.02-seed0.json"
    victim.unlink()
    report = run_sweep(load_spec(spec), out, resume=True, workers=1)
    assert (report.executed, report.skipped) == (1, 1) and victim.is_file()
    assert len(report.rows) == 2
    assert "1/1 100%" in capsys.readouterr().err  # the progress bar went to stderr


def test_the_ray_executor_gives_the_process_executors_table(tiny_sweep, tmp_path: Path) -> None:
    """Where ray is installed (the optional extra; CI does not install it), the same spec through ray's
    remote calls gives the same rows as the process pool, but for the wall time and the log's folder."""
    pytest.importorskip("ray")
    spec, out = tiny_sweep
    ray_out = tmp_path / "ray"
    assert main(["sweep", str(spec), "-o", str(ray_out), "--workers", "2", "--executor", "ray"]) == 0

    def rows(folder: Path) -> list[dict[str, str]]:
        with open(folder / "results.csv", newline="") as f:
            return sorted(
                ({k: v for k, v in r.items() if k not in {"wall_time", "log"}} for r in csv.DictReader(f)),
                key=lambda r: r["run_id"],
            )

    assert rows(ray_out) == rows(out) and len(rows(out)) == 2
    assert {p.stem for p in (ray_out / "logs").glob("*.mcap")} == {
        p.stem for p in (out / "logs").glob("*.mcap")
    }


def test_expand_is_the_full_product_with_variants() -> None:
    spec = spec_from_dict(
        {
            "name": "p",
            "scenes": ["scene1", "office:2"],
            "seeds": "0-2",
            "grid": {"stack": ["paper", "baseline"], "planner.margin": [0.1, 0.2]},
            "variants": [{"label": "a", "set": {"localizer.type": "truth"}}, {"label": "b"}],
        }
    )
    tasks = expand(spec, Path("/x"))
    assert len(tasks) == 2 * 2 * 2 * 2 * 3 == len({t.run_id for t in tasks})
    t = next(t for t in tasks if t.run_id == "office2-stack=paper-planner.margin=0.2-a-seed1")
    assert t.overrides == {"stack": "paper", "planner.margin": 0.2, "localizer.type": "truth"}
    assert t.values == {"stack": "paper", "planner.margin": 0.2, "variant": "a"} and t.seed == 1
    assert spec.grouping() == ("stack", "planner.margin", "variant")


@pytest.mark.parametrize(("k", "n"), [(0, 5), (1, 5), (3, 7), (10, 10), (37, 50), (1, 1)])
def test_wilson_interval_matches_scipy(k: int, n: int) -> None:
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(ci.low, abs=1e-12) and hi == pytest.approx(ci.high, abs=1e-12)
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_summary_groups_and_means() -> None:
    rows = [
        {"stack": "p", "outcome": "reached", "contacts": 0, "min_clearance": 0.2, "loc_error_mean": 0.1},
        {"stack": "p", "outcome": "collision", "contacts": 4, "min_clearance": -0.01, "loc_error_mean": 0.3},
        {"stack": "b", "outcome": "no_path", "contacts": 0, "min_clearance": None, "loc_error_mean": 0.0},
    ]
    p, b = summarize(rows, ["stack"])
    assert (p.key, p.n, p.successes, p.rate) == (("p",), 2, 1, 0.5)
    assert p.mean_contacts == 2 and p.mean_clearance == pytest.approx(0.095)
    assert p.mean_loc_error == pytest.approx(0.2)
    assert b.rate == 0 and math.isnan(b.mean_clearance)


def test_arrived_counts_reached_and_missed_with_its_own_interval() -> None:
    """arrived = the stack stopped at what it believed was the goal: a missed run arrived (the truth was
    outside the tolerance), a timeout or collision did not. Rows of old result files (no goal_distance,
    no goal_tolerance) still summarise, with n/a distances."""
    rows = [
        {"stack": "p", "outcome": "reached", "goal_distance": 0.1, "goal_tolerance": 0.3, "contacts": 0},
        {"stack": "p", "outcome": "missed", "goal_distance": 0.9, "goal_tolerance": 0.3, "contacts": 0},
        {"stack": "p", "outcome": "missed", "goal_distance": 0.4, "goal_tolerance": 0.3, "contacts": 2},
        {"stack": "p", "outcome": "timeout", "goal_distance": 3.0, "goal_tolerance": 0.3, "contacts": 0},
        {"stack": "p", "outcome": "collision", "goal_distance": 2.0, "goal_tolerance": 0.3, "contacts": 9},
        {"stack": "old", "outcome": "missed", "contacts": "0"},
        {"stack": "old", "outcome": "stuck", "contacts": "0"},
    ]
    p, old = summarize(rows, ["stack"])
    assert (p.n, p.successes, p.arrivals) == (5, 1, 3)
    assert (p.arrived_ci_low, p.arrived_ci_high) == wilson_interval(3, 5)
    assert p.arrived_rate == pytest.approx(0.6) and p.rate == pytest.approx(0.2)
    assert p.mean_goal_distance == pytest.approx((0.1 + 0.9 + 0.4) / 3)  # over the arrivals only
    # excess beyond the tolerance over the arrivals: 0, 0.6, 0.1 -> 95th percentile by interpolation
    assert p.p95_goal_excess == pytest.approx(0.1 + 0.9 * (0.6 - 0.1))
    assert p.runs_with_contact == 2
    assert (old.n, old.arrivals, old.successes) == (2, 1, 0)
    assert math.isnan(old.mean_goal_distance) and math.isnan(old.p95_goal_excess)


def test_a_missed_run_is_an_arrival_in_the_sweep_tables(tmp_path: Path) -> None:
    """A goal tolerance smaller than the error of a 0.1 m noisy estimate: the stack stops at its believed
    goal, the truth is outside the tolerance, the run is missed but arrived, and the table says both."""
    doc = {
        "name": "missed",
        "scenes": ["scene1"],
        "seeds": [0],
        "record": False,
        "set": {"stack": "baseline", "localizer.type": "noisy", "localizer.level": 0.1, **CLEAN},
        "grid": {"goal_tolerance": [0.01]},
    }
    report = run_sweep(spec_from_dict(doc), tmp_path / "out")
    (row,) = report.rows
    assert row["outcome"] == "missed" and row["arrived"] is True
    assert row["goal_distance"] > row["goal_tolerance"] == 0.01
    md = report.results_md.read_text()
    assert "| 0.01 | 1 | 0% (0/1) | 0-79% | 100% (1/1) | 21-100% |" in md


def test_regimes_are_named_override_bundles_on_their_own_axis() -> None:
    spec = spec_from_dict(
        {
            "name": "r",
            "scenes": ["scene1", "office:2"],
            "seeds": "0-1",
            "set": {"localizer.type": "particle_filter"},
            "grid": {"stack": ["paper", "baseline"]},
            "regimes": {
                "pf": {},
                "noisy0.3": {"localizer.type": "noisy", "localizer.level": 0.3},
            },
        }
    )
    tasks = expand(spec, Path("/x"))
    assert len(tasks) == 2 * 2 * 2 * 2 == len({t.run_id for t in tasks})
    t = next(t for t in tasks if t.run_id == "office2-stack=baseline-noisy0.3-seed1")
    assert t.overrides == {"stack": "baseline", "localizer.type": "noisy", "localizer.level": 0.3}
    assert t.values == {"stack": "baseline", "regime": "noisy0.3"}
    pf = next(t for t in tasks if t.run_id == "scene1-stack=paper-pf-seed0")
    assert pf.overrides == {"stack": "paper", "localizer.type": "particle_filter"}
    assert spec.grouping() == ("stack", "regime")


def test_plot_headline(tmp_path: Path) -> None:
    csv_path = tmp_path / "r.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["stack", "localizer.level", "outcome", "contacts", "min_clearance"])
        w.writeheader()
        for stack in ("paper", "baseline"):
            for level in (0.0, 0.1, 0.2):
                for seed in range(3):
                    ok = seed < (3 if stack == "paper" else 2 - int(level * 10))
                    w.writerow(
                        {
                            "stack": stack,
                            "localizer.level": level,
                            "outcome": "reached" if ok else "collision",
                            "contacts": 0 if ok else 5,
                            "min_clearance": 0.1,
                        }
                    )
    png = plot_headline(csv_path, tmp_path / "h.png")
    with Image.open(png) as im:
        assert im.size[0] > 600 and im.size[1] > 300
    with pytest.raises(BadInput, match="no such column"):
        plot_headline(csv_path, tmp_path / "x.png", x="planner.margin")


def test_plot_headline_against_named_regimes(tmp_path: Path) -> None:
    """A regime column makes the x axis categorical (in the file's order) and is the default x."""
    csv_path = tmp_path / "r.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=["stack", "regime", "outcome", "contacts"])
        w.writeheader()
        for stack in ("paper", "baseline"):
            for regime in ("pf", "noisy0.3"):
                for outcome in ("reached", "missed", "timeout"):
                    w.writerow({"stack": stack, "regime": regime, "outcome": outcome, "contacts": 0})
    png = plot_headline(csv_path, tmp_path / "h.png")
    with Image.open(png) as im:
        assert im.size[0] > 1200 and im.size[1] > 300


def test_headline_spec_is_valid() -> None:
    """At least 60 runs per stack and regime, on held-out seeds (tuning used run seeds 0-4 and offices 0-9)."""
    spec = load_spec(REPO / "sweeps" / "headline.yaml")
    tasks = expand(spec, Path("/x"))
    regimes = ["pf", "paper_hits", "degraded", "ekf", "noisy0.1", "noisy0.2", "noisy0.3", "noisy0.5"]
    assert list(spec.regimes) == regimes and spec.grid["stack"] == ["paper", "robust", "baseline"]
    per_cell: dict[tuple[str, str], int] = {}
    for t in tasks:
        key = (t.values["stack"], t.values["regime"])
        per_cell[key] = per_cell.get(key, 0) + 1
    assert len(per_cell) == 3 * 8 and min(per_cell.values()) >= 60
    assert min(spec.seed_list()) >= 100
    offices = [s for s in spec.scenes if s.startswith("office:")]
    assert len(offices) >= 8 and all(int(s.split(":")[1]) >= 10 for s in offices)
    noisy = next(t for t in tasks if t.values["regime"] == "noisy0.3")
    assert noisy.overrides["localizer.type"] == "noisy" and noisy.overrides["localizer.level"] == 0.3


@pytest.mark.parametrize(
    ("doc", "field"),
    [
        ({"name": "x", "sceens": ["scene1"]}, "sceens"),
        ({"name": "x"}, "scenes"),
        ({"name": "x", "scenes": ["scene1"], "seeds": "2-1"}, "seeds"),
        ({"name": "x", "scenes": ["scene1"], "seeds": [-1]}, "seeds"),
        ({"name": "x", "scenes": ["scene1"], "grid": {"stack": "paper"}}, "grid"),
        ({"name": "x", "scenes": ["scene1"], "group_by": ["colour"]}, "group_by"),
        ({"name": "x", "scenes": ["scene1"], "variants": [{"label": "a"}, {"label": "a"}]}, "variants"),
        ({"name": "x", "scenes": ["scene1"], "regimes": {"pf": "particle_filter"}}, "regimes.pf"),
        ({"name": "x", "scenes": ["scene1"], "regimes": ["pf"]}, "regimes"),
        ("name: [unclosed", "line 1"),
        ("- just\n- a list\n", None),
    ],
)
def test_bad_specs_name_the_file_and_field(tmp_path: Path, doc: object, field: str | None) -> None:
    path = _write(tmp_path, doc)
    with pytest.raises(BadInput) as err:
        load_spec(path)
    assert err.value.source == str(path)
    if field is not None:
        assert err.value.field == field


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"grid": {"planner.type": ["grid_astar", "grid_astra"]}}, "grid.planner.type"),
        ({"set": {"localizer.type": "noisy", "localizer.levle": 0.1}}, "set.localizer.levle"),
        ({"scenes": ["no_such_scene"]}, "scenes"),
        ({"variants": [{"label": "v", "set": {"controller.type": "tunel"}}]}, "variants.v"),
        ({"regimes": {"ok": {}, "bad": {"localizer.levle": 0.1}}}, "regimes.bad.localizer.levle"),
    ],
)
def test_specs_that_name_bad_components_fail_before_any_run(tmp_path: Path, extra: dict, field: str) -> None:
    path = _write(tmp_path, {"name": "x", "scenes": ["scene1"], **extra})
    with pytest.raises(BadInput) as err:
        run_sweep(load_spec(path), tmp_path / "out", source=str(path))
    assert (err.value.source, err.value.field) == (str(path), field)
    assert not (tmp_path / "out" / "runs").exists()


def test_cli_options_are_checked(tmp_path: Path, capsys) -> None:
    spec = _write(tmp_path, TINY)
    out = tmp_path / "o"
    assert main(["sweep", str(spec), "-o", str(out), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    try:
        import ray  # noqa: F401
    except ImportError:
        assert main(["sweep", str(spec), "-o", str(out), "--executor", "ray"]) == 2
        assert "ray is not installed" in capsys.readouterr().err
    assert main(["sweep", str(tmp_path / "missing.yaml"), "-o", str(out)]) == 2
