"""Batch runs: Dask end-to-end, resumability, failures, the written tables."""
import csv
import io
import json

import numpy as np
import pytest

from dataclasses import asdict

from brdfactor.errors import InputError
from brdfactor.evaluation.batch import Material, collect, expand_inputs, load_records, run_batch, run_task
from brdfactor.evaluation.tables import margins, quartiles, summary_markdown
from brdfactor.testing import shared_path

pytest.importorskip("distributed")

MATERIALS = ["blinn-phong:n=30", "lambert"]
FAST = dict(methods="paper,svd1", validation=2000, image_size=24, samples=4000, progress=False)
FAST_TASK = {"seed": 0, "validation": 2000, "images": ["sphere"], "image_size": 24, "k": 5, "samples": 4000}


def _corrupt(tmp_path):
    p = tmp_path / "broken.binary"
    p.write_bytes(np.array([90, 90, 180], dtype=np.int32).tobytes() + b"\x00" * 100)  # MERL header, truncated
    return p


@pytest.mark.slow
def test_batch_end_to_end_resume_and_failure(tmp_path):
    out = tmp_path / "out"
    logs = []
    rep = run_batch(MATERIALS, out, workers=2, log=logs.append, **FAST)
    assert rep.materials == 2 and rep.tasks == 4
    assert rep.ran == 4 and rep.failed == 0 and rep.skipped == 0
    for key in ("blinn-phong_n=30", "lambert"):
        for meth in ("paper", "svd1"):
            d = out / "results" / key
            rec = json.loads((d / f"{meth}.json").read_text())
            assert rec["status"] == "ok" and np.isfinite(rec["rel_rms"]) and (d / rec["model_file"]).is_file()
            assert 0 <= rec["rel_rms_trim"] <= rec["rel_rms"]
    # a task that fails at run time is recorded (error.json) and counted, the others go on
    fail = run_task(asdict(Material("broken", str(tmp_path / "gone.binary"), "merl")), "svd1", str(out),
                    {**FAST_TASK, "limit_threads": False})
    assert fail["status"] == "error" and "gone.binary" in fail["error"]
    assert (out / "results" / "broken" / "svd1.error.json").is_file()
    collect(out)
    # the outputs parse
    recs = json.loads((out / "results.json").read_text())
    assert len(recs) == 5 and sum(r["status"] == "ok" for r in recs) == 4
    rows = list(csv.DictReader(io.StringIO((out / "results.csv").read_text())))
    assert len(rows) == 5 and {r["method"] for r in rows} == {"paper", "svd1"}
    md = (out / "summary.md").read_text()
    assert "| svd1 | 2 |" in md and "## Failed tasks" in md and "broken" in md
    # Lambert is exactly separable: both baselines reproduce it to 8-bit precision
    lam = {r["method"]: r for r in recs if r["material"] == "lambert"}
    assert lam["svd1"]["rel_rms_float"] < 1e-6

    # a corrupt file named on the command line: refused before anything is written
    from brdfactor.cli.main import main
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*")}
    args = ["-o", str(out), "--methods", "paper,svd1", "--samples", "4000", "--workers", "0",
            "--validation", "2000", "--size", "24x24", "--no-progress"]
    assert main(["batch", *MATERIALS, str(_corrupt(tmp_path)), *args]) == 2
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*")} == before
    # second run (through the CLI, in-process): the 4 finished tasks are skipped
    assert main(["batch", *MATERIALS, *args]) == 0
    after = {p: p.stat().st_mtime_ns for p in before if p.suffix == ".json" and p.parent.parent.name == "results"
             and "error" not in p.name}
    assert after == {p: before[p] for p in after}  # finished tasks were not redone
    rep2 = run_batch(MATERIALS, out, workers=0, log=logs.append, **FAST)
    assert rep2.skipped == 4 and rep2.ran == 0 and rep2.failed == 0
    assert any("4 already done" in line for line in logs)


def test_expand_inputs_folder_and_curet(tmp_path):
    (tmp_path / "notes.md").write_text("hello")
    (tmp_path / "junk.bin").write_bytes(b"\x01\x02")
    _corrupt(tmp_path)  # found in a folder: skipped with the reader's message
    mats, notes = expand_inputs([str(tmp_path), "ggx"])
    assert [m.spec for m in mats] == ["ggx"] and [m.key for m in mats] == ["ggx"]
    assert any("junk.bin" in n for n in notes) and any("notes.md" in n for n in notes)
    assert any("broken.binary" in n and "truncated" in n for n in notes)
    path = shared_path("curet", "abrdf.dat")
    mats, _ = expand_inputs([str(path)])
    assert len(mats) == 61 and mats[0].spec.endswith("#1") and mats[0].dataset == "curet"
    assert len({m.key for m in mats}) == 61 and mats[4].key == "curet-05-leather"
    mats, _ = expand_inputs([str(path.parent)])  # the folder (table.txt and abrdf.dat): the same 61, once
    assert len(mats) == 61


@pytest.mark.parametrize("member", ["5", "leather", "05", "Leather", "sample05"])
def test_materials_are_named_by_file_and_canonical_member(member):
    path = shared_path("curet", "abrdf.dat")
    (m,), _ = expand_inputs([f"{path}#{member}"])
    assert m.key == "curet-05-leather" and m.spec == f"{path}#5" and m.dataset == "curet"
    whole, _ = expand_inputs([str(path)])
    assert whole[4] == m  # the same material (and results folder) as in the whole database


@pytest.mark.parametrize("inputs", [["abrdf.dat#5", "abrdf.dat#leather"], ["abrdf.dat", "abrdf.dat#leather"],
                                    ["abrdf.dat", "."], ["lambert", "lambert"]])
def test_a_material_named_twice_is_an_error(inputs):
    folder = shared_path("curet", "abrdf.dat").parent
    specs = [i if i == "lambert" else str(folder / i) for i in inputs]
    with pytest.raises(InputError, match="duplicate input"):
        expand_inputs(specs)


def test_tables_quartiles_and_margins():
    assert quartiles([1, 2, 3, 4, 5, float("nan"), None]) == (3.0, 2.0, 4.0, 5)
    recs = []
    for i, (b, p) in enumerate([(0.1, 0.2), (0.3, 0.2), (0.1, 0.4)]):
        recs += [{"material": f"m{i}", "dataset": "d", "method": "best", "status": "ok", "rel_rms": b},
                 {"material": f"m{i}", "dataset": "d", "method": "paper", "status": "ok", "rel_rms": p}]
    (row,) = margins(recs, metrics=("rel_rms",))
    assert row["wins"] == 2 and row["n"] == 3 and row["losses"] == ["m1"]
    assert row["median_margin"] == pytest.approx(0.1)
    md = summary_markdown(recs + [{"material": "x", "method": "paper", "status": "error", "error": "boom"}])
    assert "| best | 3 |" in md and "m1" in md and "boom" in md


def test_trimmed_rel_rms_in_every_batch_output(tmp_path):
    """One quick task, collected: the trimmed relative RMS is in the record, results.json,
    results.csv (beside rel_rms) and summary.md (a column and a margin row of best)."""
    done = run_task(asdict(Material("lambert", "lambert", "analytic")), "svd1", str(tmp_path),
                    {**FAST_TASK, "images": [], "limit_threads": False})
    assert done["status"] == "ok"
    rec = json.loads((tmp_path / "results" / "lambert" / "svd1.json").read_text())
    assert 0 <= rec["rel_rms_trim"] <= rec["rel_rms"]
    assert rec["rel_rms_trim_float"] <= rec["rel_rms_float"]
    files = collect(tmp_path)
    (js,) = json.loads(files["json"].read_text())
    assert js["rel_rms_trim"] == rec["rel_rms_trim"]
    header = files["csv"].read_text().splitlines()[0].split(",")
    assert header.index("rel_rms_trim") == header.index("rel_rms") + 1 and "rel_rms_trim_float" in header
    (row,) = csv.DictReader(io.StringIO(files["csv"].read_text()))
    assert float(row["rel_rms_trim"]) == pytest.approx(rec["rel_rms_trim"])
    md = files["summary"].read_text()
    assert "| rel RMS | rel RMS trimmed |" in md and "worst 0.1 %" in md
    recs = [{"material": f"m{i}", "dataset": "d", "method": meth, "status": "ok", "rel_rms": 1.0,
             "rel_rms_trim": t} for i, (a, b) in enumerate([(0.1, 0.2), (0.3, 0.2)]) for meth, t in
            (("best", a), ("paper", b))]
    md = summary_markdown(recs)
    assert "| d | paper | rel RMS trimmed | 0.000 [-0.050, 0.050] | 1 / 2 | m1 |" in md


def test_load_records_prefers_success(tmp_path):
    d = tmp_path / "results" / "m"
    d.mkdir(parents=True)
    (d / "paper.json").write_text(json.dumps({"material": "m", "method": "paper", "status": "ok"}))
    (d / "paper.error.json").write_text(json.dumps({"material": "m", "method": "paper", "status": "error"}))
    (d / "best.error.json").write_text("{not json")
    recs = load_records(tmp_path)
    assert [(r["method"], r["status"]) for r in recs] == [("best", "error"), ("paper", "ok")]
