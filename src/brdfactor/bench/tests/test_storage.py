"""``bench storage``: every point within its budget, best at each budget the auto model of it,
the summary a median of the paired records, the figure and JSON written."""
import json

import pytest

from brdfactor.cli.main import main


def test_bench_storage_small(tmp_path, capsys):
    out, fig = tmp_path / "s.json", tmp_path / "s.png"
    rc = main(["bench", "storage", "blinn-phong:n=40", "--budgets", "300,900", "--samples", "3000",
               "--validation", "3000", "--methods", "best,nmf-hd,ggx1", "--figure", str(fig), "-o", str(out)])
    assert rc == 0 and fig.stat().st_size > 1000
    res = json.loads(out.read_text())
    recs = res["records"]
    for r in recs:
        if r["budget"] is not None:
            assert r["storage_bytes"] <= r["budget"]
    best = {r["budget"]: r for r in recs if r["method"] == "best"}
    assert set(best) == {300, 900} and best[900]["log_rmse"] <= best[300]["log_rmse"] * 1.05
    assert all(r["method"] in ("best", "nmf-hd", "ggx1") for r in recs)
    assert {row["budget"] for row in res["summary"]} == {300, 900}
    assert "ratio" in capsys.readouterr().out


@pytest.mark.parametrize("bad, word", [(["--budgets", "x"], "--budgets"), (["--methods", "nope"], "unknown methods"),
                                       (["--budgets", "0"], "positive")])
def test_bench_storage_bad_options(bad, word, capsys):
    assert main(["bench", "storage", "lambert", *bad]) == 2
    err = capsys.readouterr().err
    assert word in err and "Traceback" not in err


def test_bench_storage_holds_out_scattered_measurements(tmp_path):
    """On scattered measurements (CURET) every point is K-fold held out: each prediction comes
    from a fold that did not see it, so it errs more than the same method fitted to all of them."""
    from brdfactor import open_source
    from brdfactor.baselines.ngan2005 import fit_ngan2005
    from brdfactor.factor.metrics import errors
    from brdfactor.testing import shared_path

    spec = f"{shared_path('curet', 'abrdf.dat')}#5"
    out = tmp_path / "s.json"
    assert main(["bench", "storage", spec, "--budgets", "200,300", "--methods", "best,ggx1", "--folds", "3",
                 "-o", str(out)]) == 0
    recs = {(r["method"], r["budget"]): r for r in json.loads(out.read_text())["records"]}
    assert set(recs) == {("best", 300), ("ggx1", None)}  # 200 B is below the smallest scattered model
    assert all(r["scored"] == "3-fold held-out measurements" for r in recs.values())
    ss = open_source(spec).samples()
    inside = errors(fit_ngan2005(open_source(spec), lobes=1, seed=0).eval(ss.wi, ss.wo), ss.f, ss.valid)
    assert recs[("ggx1", None)]["rel_rms"] > inside["rel_rms"]
