"""`cablekit reproduce`: the quick study end to end, the schema, failure handling."""

from __future__ import annotations

import copy
import json
import re
from dataclasses import asdict

import jsonschema
import pytest

from cablekit.cli import main
from cablekit.errors import InputError
from cablekit.report import load_schema, reproduce
from cablekit.report import stages as stages_mod
from cablekit.report.markdown import markdown_to_html
from cablekit.report.runner import Context, Stage, StageOutput, run_stages
from cablekit.simulation import DEFAULT_ERRORS

STAGE_NAMES = ["checks", "workspace", "trajectory", "tilt", "view"]


@pytest.fixture
def quick_run(tmp_path):
    # One test uses the whole quick study (a module fixture would run once per xdist worker).
    out = tmp_path / "out"
    rc = main(["reproduce", "--out", str(out), "--quick", "--no-progress"])
    return rc, out


def _validate(doc):
    schema = load_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    errors = [
        f"{e.json_path}: {e.message}"
        for e in jsonschema.Draft202012Validator(schema).iter_errors(doc)
    ]
    assert errors == []


def test_quick_study_writes_every_section_and_valid_results(quick_run):
    rc, out = quick_run
    html = (out / "report.html").read_text()
    doc = json.loads((out / "results.json").read_text())
    failed = {k: v["error"] for k, v in doc["stages"].items() if v["status"] != "ok"}
    assert failed == {} and rc == 0 and doc["status"] == "ok"
    assert list(doc["stages"]) == STAGE_NAMES
    for name in STAGE_NAMES:
        assert f'id="stage-{name}"' in html
    assert 'id="errata"' in html and 'id="conventions"' in html
    assert "Eq. 12" in html  # erratum 1 is listed
    assert "beside the paper" in html
    # Every figure the report shows exists beside it.
    for src in re.findall(r'<img src="([^"]+)"', html):
        assert (out / src).is_file() and (out / src).stat().st_size > 5000
    figures = [f for s in doc["stages"].values() for f in s["figures"]]
    assert len(figures) >= 8 and all((out / f).is_file() for f in figures)
    assert (out / "view.html").stat().st_size > 1_000_000
    assert (out / "view_tilt_cdsmg-a.html").stat().st_size > 1_000_000
    assert not list(out.rglob(".*.part")) and not list(out.rglob(".*.png"))
    _check_results(doc)


def _check_results(doc):
    """results.json validates against its schema and holds the headline numbers."""
    _validate(doc)
    assert doc["mode"] == "quick" and doc["schema"] == "cablekit-reproduce/1"
    ch = doc["stages"]["checks"]["numbers"]
    # The design's self-check (section 8) and the Eq. 8 transmission (erratum 1).
    assert ch["jdd_matches_eq8"] is True
    assert ch["self_check_max_error_N"] < 0.006
    for r in ("cdsmg-a", "cdsmg-b", "cdsmg-c"):
        fk = ch["robots"][r]["fk_ik"]
        assert fk["success_rate"] == 1.0 and fk["max_position_error_m"] < 1e-9
        tr = ch["robots"][r]["transmission"]
        assert tr["pulley_rate_identity_error"] < 1e-9
        assert tr["max_reachability_residual_m"] < 1e-9
        pj = ch["robots"][r]["paper_jacobian"]
        # Erratum 5: J_m differs from the exact Jacobian only on the loop's branches.
        assert pj["max_difference_other_rows"] < 1e-12 < 1e-3 < pj["max_difference_loop_rows"]
    tr = doc["stages"]["trajectory"]["numbers"]["robots"]["cdsmg-b"]
    assert tr["feasible"] and tr["max_cable_speed"] < tr["cable_speed_limit"]
    tilt = doc["stages"]["tilt"]["numbers"]
    assert len(tilt["runs"]) == 4
    # Quick mode simulates the first seconds only, and says so; the errors are the model's.
    assert tilt["simulated_s"] == stages_mod.SETTINGS["quick"]["simulation_duration_s"]
    assert tilt["errors"] == asdict(DEFAULT_ERRORS)
    n_mc = stages_mod.SETTINGS["quick"]["monte_carlo_samples"]
    for r in ("cdsmg-b", "cdsmg-a"):
        mc = tilt["monte_carlo"][r]
        assert mc["samples"] == n_mc and mc["failed"] == 0
        d = mc["max_imu_angle_deg"]
        assert 0 <= d["mean"] <= d["max"] and d["p95"] <= d["max"]
        # The IMU angle of a run is the largest of its |roll|, |pitch|, |yaw|.
        run = [x for x in tilt["runs"] if x["robot"] == r and x["case"] == "ideal"][0]
        assert tilt["max_imu_angle_deg"][r] >= max(
            run["max_roll_deg"], run["max_pitch_deg"], run["max_yaw_deg"]
        )
    ws = doc["stages"]["workspace"]["numbers"]
    assert set(ws["arrangements"]) == {"cdsmg-a", "cdsmg-b", "cdsmg-c"}
    # cdsmg-a (4 cables, 5 branches) has only the reduced model (design section 5).
    assert ws["arrangements"]["cdsmg-a"]["by_model"]["full"] is None
    assert ws["arrangements"]["cdsmg-b"]["static_model"] == "full"
    b = ws["arrangements"]["cdsmg-b"]
    assert b["volume_m3"] == b["by_model"]["full"]["volume_m3"] > 0 and b["home_feasible"]
    assert doc["stages"]["view"]["numbers"]["frames"] == 40
    quantities = [c["quantity"] for c in doc["comparisons"]]
    assert any("Largest WFW" in q for q in quantities)
    assert any("6 cables" in q for q in quantities)


def _schema_errors(doc):
    return list(jsonschema.Draft202012Validator(load_schema()).iter_errors(doc))


def test_schema_rejects_incomplete_or_mistyped_results(quick_doc_template):
    # The schema can fail: every mutation of a valid document below must be rejected.
    doc = quick_doc_template
    assert _schema_errors(doc) == []

    def mutated(edit):
        d = copy.deepcopy(doc)
        edit(d)
        return _schema_errors(d)

    checks = doc["stages"]["checks"]
    assert mutated(lambda d: d["stages"]["checks"]["numbers"].pop("self_check_max_error_N"))
    assert mutated(lambda d: d["stages"].pop("tilt"))
    assert mutated(lambda d: d["settings"].pop("monte_carlo_samples"))
    assert mutated(lambda d: d["stages"]["checks"].update(error="boom"))  # ok with an error
    assert mutated(lambda d: d["stages"]["checks"].update(status="failed", error="boom"))
    assert mutated(lambda d: d["stages"]["checks"].update(status="done"))
    assert mutated(lambda d: d["comparisons"].append({"stage": "checks"}))
    assert mutated(lambda d: d.update(schema="cablekit-reproduce/0"))
    # A failed stage has its error and no numbers: valid.
    assert not mutated(
        lambda d: d["stages"]["checks"].update(status="failed", error="boom", numbers={})
    )
    assert checks["status"] == "ok"


@pytest.fixture
def quick_doc_template():
    """A valid results.json built from stage outputs, without running the study."""
    from cablekit.report import results_document
    from cablekit.report.runner import StageResult

    empty = [StageResult(n, n, "failed", 0.0, StageOutput(), error="not run") for n in STAGE_NAMES]
    ok_checks = StageResult(
        "checks",
        "Checks",
        "ok",
        0.1,
        StageOutput(numbers=_CHECKS_NUMBERS),
    )
    meta = {
        "cablekit_version": "0",
        "created": "2026-01-01T00:00:00Z",
        "mode": "quick",
        "settings": dict(stages_mod.SETTINGS["quick"]),
        "status": "failed",
        "duration_s": 0.1,
    }
    return results_document([ok_checks] + empty[1:], meta)


_TR = {
    "motor_from_drum_identity_error": 0.0,
    "max_reachability_residual_m": 0.0,
    "drum_rate_consistency_error": 0.0,
    "pulley_rate_identity_error": 0.0,
    "cable_12_3_rate_error": 0.0,
}
_CHECKS_NUMBERS = {
    "random_poses": 1,
    "seed": 1,
    "jdd_matches_eq8": True,
    "jdd_max_error": 0.0,
    "self_check_tensions_N": [1.0] * 7,
    "self_check_reference_N": [1.0] * 7,
    "self_check_max_error_N": 0.0,
    "self_check_feasible": True,
    "robots": {
        r: {
            "transmission": _TR,
            "fk_ik": {
                "poses": 1,
                "success_rate": 1.0,
                "max_position_error_m": 0.0,
                "max_alpha_error_rad": 0.0,
                "max_iterations": 1,
            },
            "paper_jacobian": {"max_difference_loop_rows": 0.1, "max_difference_other_rows": 0.0},
        }
        for r in ("cdsmg-a", "cdsmg-b", "cdsmg-c")
    },
}


def test_out_dir_of_something_else_is_refused_even_with_force(tmp_path, monkeypatch, capsys):
    (tmp_path / "old.txt").write_text("x")
    for force in (False, True):
        with pytest.raises(InputError, match="not a reproduction folder written by cablekit"):
            reproduce(tmp_path, quick=True, force=force)
    assert main(["reproduce", "--out", str(tmp_path), "--quick", "--force"]) == 1
    err = capsys.readouterr().err
    assert "a folder with 1 entry (old.txt)" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.txt"]
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="a regular file .*not written by cablekit"):
        reproduce(tmp_path / "file")
    with pytest.raises(InputError, match=r"--out: cannot create .*file is a regular file"):
        reproduce(tmp_path / "file" / "sub")
    assert main(["reproduce", "--out", str(tmp_path / "file" / "sub"), "--quick"]) == 1
    err = capsys.readouterr().err
    assert "--out: cannot create" in err and "Traceback" not in err
    # A reproduction folder written earlier: refused without --force, replaced with it (here
    # only the cheap view stage runs); a file someone put into it stays.
    monkeypatch.setattr(stages_mod, "STAGES", (stages_mod.STAGES[-1],))
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out), "--quick"]) == 0
    (out / "mine.txt").write_text("x")
    assert main(["reproduce", "--out", str(out), "--quick"]) == 1
    assert "written earlier; pass --force" in capsys.readouterr().err
    assert main(["reproduce", "--out", str(out), "--quick", "--force"]) == 0
    assert (out / "report.html").exists() and (out / "mine.txt").exists()


def _boom(ctx):
    raise RuntimeError("the solver exploded")


def test_failing_stage_is_reported_and_exit_is_nonzero(tmp_path, monkeypatch, capsys):
    # Every study stage fails except the view: the report and results.json are still
    # written, the failures are marked with their errors, and the exit code is 1.
    failing = tuple(
        Stage(s.name, s.title, _boom, s.claims) if s.name != "view" else s
        for s in stages_mod.STAGES
    )
    monkeypatch.setattr(stages_mod, "STAGES", failing)
    out = tmp_path / "out"
    rc = main(["reproduce", "--out", str(out), "--quick"])
    captured = capsys.readouterr()
    assert rc == 1
    assert "4 stage(s) failed" in captured.err and "Traceback" not in captured.err
    doc = json.loads((out / "results.json").read_text())
    _validate(doc)
    assert doc["status"] == "failed"
    for name in ("checks", "workspace", "trajectory", "tilt"):
        st = doc["stages"][name]
        assert st["status"] == "failed" and st["error"] == "RuntimeError: the solver exploded"
        assert st["numbers"] == {}
    assert doc["stages"]["view"]["status"] == "ok"
    assert doc["stages"]["view"]["numbers"]["workspace_shown"] is False
    assert doc["stages"]["view"]["numbers"]["tilt_file"] is None
    html = (out / "report.html").read_text()
    assert html.count("the solver exploded") >= 4 and "[failed]" in html
    # The paper's claims of a failed stage are listed, marked as not computed.
    ws = [c for c in doc["comparisons"] if c["stage"] == "workspace"]
    assert ws and ws[0]["ours"] is None and "not computed" in ws[0]["note"]


def test_runner_records_errors_and_later_stages_still_run(tmp_path):
    ran = []

    def needs(ctx):
        ctx.need("thing", "first")

    def fine(ctx):
        ran.append(True)
        return StageOutput(numbers={"x": 1})

    ctx = Context(tmp_path, True, {})
    res = run_stages(
        [Stage("first", "F", _boom), Stage("second", "S", needs), Stage("third", "T", fine)],
        ctx,
        progress=False,
    )
    assert [r.status for r in res] == ["failed", "failed", "ok"]
    assert "needs the results of the 'first' stage" in res[1].error
    assert "Traceback" in res[0].traceback and ran == [True]


def test_markdown_subset():
    md = (
        "# Title\n\nSome `code` and **bold** text, a [link](page.md).\n\n"
        "- one\n- two\n  continued\n\n1. first\n2. second\n\n"
        "| a | b |\n|---|---|\n| 1 | 2 |\n\n```\nx < y\n```\n<script>alert(1)</script>\n"
    )
    md += "[x](javascript:alert(1))\n\n## Title\n"
    html = markdown_to_html(md, heading_offset=1).replace("\n", "")
    assert '<h2 id="title">Title</h2>' in html
    assert '<h3 id="title-1">Title</h3>' in html  # ids are unique within the page
    assert "<code>code</code>" in html and "<strong>bold</strong>" in html
    assert '<a href="page.md">link</a>' in html
    assert "<ul><li>one</li><li>twocontinued</li></ul>" in html
    assert "<ol><li>first</li><li>second</li></ol>" in html
    assert "<th>a</th>" in html and "<td>2</td>" in html
    assert "<pre><code>x &lt; y</code></pre>" in html
    assert "<script>" not in html and 'href="javascript' not in html


def test_report_internal_links_resolve():
    """Every in-page link of the report (the conventions page's included) has its target."""
    from cablekit.report import html as html_mod
    from cablekit.report.runner import StageResult

    if html_mod.conventions_page() is None:
        pytest.skip("no docs/conventions.md beside the package")
    meta = {"version": "x", "created": "now", "mode": "quick", "duration_s": 1.0, "status": "ok"}
    res = [StageResult("view", "View", "ok", 0.1, StageOutput())]
    page = html_mod.report_html(res, meta)
    ids = set(re.findall(r'id="([^"]+)"', page))
    links = set(re.findall(r'href="#([^"]+)"', page))
    assert links and links <= ids, sorted(links - ids)


def test_progress_display_by_stage(tmp_path, capsys):
    def fine(ctx):
        return StageOutput()

    ctx = Context(tmp_path, True, {})
    run_stages(
        [Stage("a", "First stage", fine), Stage("b", "Second stage", _boom)], ctx, progress=True
    )
    err = capsys.readouterr().err
    assert "ok" in err and "First stage" in err and "failed" in err and "Second stage" in err
    run_stages([Stage("a", "Quiet stage", fine)], ctx, progress=False)
    assert "Quiet stage" not in capsys.readouterr().err


def test_report_renders_the_conventions_page(monkeypatch):
    from cablekit.report import html as html_mod
    from cablekit.report.runner import StageResult

    meta = {"version": "x", "created": "now", "mode": "quick", "duration_s": 1.0, "status": "ok"}
    res = [StageResult("view", "View", "ok", 0.1, StageOutput(notes=["a <b> note"]))]
    monkeypatch.setattr(
        html_mod,
        "conventions_page",
        lambda: ("docs/conventions.md", "# Conventions\n\n## Units\n\n- SI: `m`\n"),
    )
    page = html_mod.report_html(res, meta)
    assert '<h3 id="units">Units</h3>' in page and "<code>m</code>" in page
    # The section has the page's title: it is not repeated.
    assert page.count(">Conventions</h") == 1
    assert "a &lt;b&gt; note" in page  # stage text is escaped
    monkeypatch.setattr(html_mod, "conventions_page", lambda: None)
    page = html_mod.report_html(res, meta)
    assert "Rz(yaw) Ry(pitch) Rx(roll)" in page  # the built-in summary instead
