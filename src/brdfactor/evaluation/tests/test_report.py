"""The results report: a static page whose every image loads (checked in headless
Chromium), a metrics row per method with the true best highlighted, atomic output."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import brdfactor
from brdfactor.evaluation import figures, report
from brdfactor.testing import TOL, unavailable

METHODS = ("paper", "best", "svd1")
#: small and fast: the page's structure, not the fits' quality, is under test
QUICK = dict(methods=",".join(METHODS), size=48, gpu=False, samples=4000, validation=2000,
             lams=(0.01, 1.0), resolutions=(8, 16), progress=False)


class _Page(HTMLParser):
    """Images, external references and the metrics table of a page."""

    def __init__(self):
        super().__init__()
        self.imgs, self.refs, self.scripts, self.rows = [], [], 0, []
        self._in_metrics = self._in_cell = False
        self._row = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs.append(a.get("src", ""))
        for key in ("src", "href"):
            if key in a:
                self.refs.append(a[key])
        if tag == "script":
            self.scripts += 1
        if tag == "table" and a.get("class") == "metrics":
            self._in_metrics = True
        if self._in_metrics and tag == "tr":
            self._row = []
        if self._in_metrics and tag in ("td", "th") and self._row is not None:
            self._row.append(["", tag, a.get("class")])
            self._in_cell = True

    def handle_endtag(self, tag):
        if tag == "table":
            self._in_metrics = False
        if tag in ("td", "th"):
            self._in_cell = False
        if tag == "tr" and self._row is not None and self._in_metrics:
            self.rows.append(self._row)
            self._row = None

    def handle_data(self, data):
        if self._in_cell and self._row:
            self._row[-1][0] += data


def _parse(path) -> _Page:
    p = _Page()
    p.feed(Path(path).read_text(encoding="utf-8"))
    return p


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "report"
    res = report.build_report(["satin"], out, **QUICK)
    return out, res


@pytest.mark.slow
def test_files_and_images(built):
    from PIL import Image

    out, res = built
    assert res["index"] == out / "index.html" and res["index"].is_file()
    page = _parse(out / "index.html")
    # factor maps, slices, sweeps, sphere renders
    assert len(page.imgs) == 4
    for src in page.imgs:
        assert not re.match(r"^[a-z]+:|^/", src), f"image link {src!r} is not relative"
        f = out / src
        assert f.is_file() and f.parent == out / "img"
        with Image.open(f) as im:
            assert im.format == "PNG"
            im.verify()
    # offline: no external reference, no script, no stray temporary folder beside it
    assert all(not re.match(r"^(https?:)?//", r) for r in page.refs)
    assert page.scripts == 0 and "<link" not in (out / "index.html").read_text()
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]
    text = (out / "index.html").read_text()
    assert "How to read this" in text and brdfactor.__version__ in text


@pytest.mark.slow
def test_metrics_table(built):
    out, res = built
    page = _parse(out / "index.html")
    header, body = page.rows[0], page.rows[1:]
    assert [r[0][0] for r in body] == list(METHODS)
    names = [c[0] for c in header]
    assert names[0] == "method" and len(names) == 1 + len(report.COLUMNS) + 1 and names[-1] == "α (RGB)"
    data = json.loads((out / "report.json").read_text())["materials"][0]["methods"]
    for j, (key, _h, _f, better) in enumerate(report.COLUMNS, start=1):
        vals = [data[m][key] for m in METHODS]
        assert all(v is not None and np.isfinite(v) for v in vals), key
        best = max(vals) if better == "max" else min(vals)
        marked = [m for m, r in zip(METHODS, body) if r[j][2] == "best"]
        assert marked == [m for m in METHODS if data[m][key] == best], key
    # the numbers are the evaluation's: the homomorphic fit beats 1-term SVD on satin
    assert data["paper"]["rel_rms"] < data["svd1"]["rel_rms"]
    # the trimmed relative RMS beside the full one (the evaluation's figure, never above it)
    assert names[names.index("rel RMS") + 1] == "rel RMS trimmed"
    assert all(0 <= data[m]["rel_rms_trim"] <= data[m]["rel_rms"] for m in METHODS)
    assert data["paper"]["psnr"] > data["svd1"]["psnr"]


def test_metrics_table_best_unit():
    html = report.metrics_table({"a": {"rel_rms": 0.5, "psnr": 30.0, "storage_bytes": 10},
                                 "b": {"rel_rms": 0.2, "psnr": 20.0, "storage_bytes": None}})
    p = _Page()
    p.feed(html)
    a, b = p.rows[1], p.rows[2]
    col = {k: j for j, (k, *_r) in enumerate(report.COLUMNS, start=1)}
    assert b[col["rel_rms"]][2] == "best" and a[col["rel_rms"]][2] is None
    assert a[col["psnr"]][2] == "best" and b[col["psnr"]][2] is None
    assert b[col["storage_bytes"]][0] == "—" and a[col["storage_bytes"]][2] is None  # one value: no contest
    assert a[col["rel_rms_trim"]][0] == "—"  # a figure the results lack: a dash, no error
    # Venus columns go after the sphere's image columns, whatever precedes them
    html = report.metrics_table({"a": {"psnr_venus": 30.0}})
    p = _Page()
    p.feed(html)
    names = [c[0] for c in p.rows[0]]
    assert names[names.index("ꟻLIP") + 1:names.index("ꟻLIP") + 3] == ["PSNR Venus (dB)", "ꟻLIP Venus"]


def test_report_of_scattered_measurements_scores_the_held_out_sphere(tmp_path):
    """A scattered source's table adds the sphere of each method's held-out predictions
    (its PSNR column's reference is the interpolant the separable baselines are fitted to)."""
    from brdfactor.testing import shared_path

    spec = f"{shared_path('curet', 'abrdf.dat')}#5"
    res = report.build_report([spec], tmp_path / "r", **{**QUICK, "methods": ("paper-fast", "svd-k"), "do_sweeps": False})
    (mat,) = res["materials"]
    for m in mat["methods"].values():
        assert 20 < m["psnr_heldout"] < 60
    p = _Page()
    p.feed(report.metrics_table(mat["methods"]))
    names = [c[0] for c in p.rows[0]]
    assert names[names.index("ꟻLIP") + 1] == "PSNR held out (dB)"


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _loaded(browser, html: Path):
    """``(images loaded, images)`` of *html* in headless Chromium (after its load event)."""
    profile = tempfile.mkdtemp(prefix="brdf-chromium-")
    args = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            f"--user-data-dir={profile}", "--virtual-time-budget=5000",
            "--dump-dom", html.resolve().as_uri()]
    try:
        dom = subprocess.run(args, capture_output=True, text=True, timeout=60).stdout
    finally:
        shutil.rmtree(profile, ignore_errors=True)
    m = re.search(r"<title>loaded (\d+)/(\d+)</title>", dom)
    assert m, f"no result from Chromium: {dom[:300]!r}"
    return int(m.group(1)), int(m.group(2))


CHECK = ('<script>window.addEventListener("load",function(){var a=document.images,n=0;'
         'for(var i=0;i<a.length;i++){if(a[i].complete&&a[i].naturalWidth>0)n++;}'
         'document.title="loaded "+n+"/"+a.length;});</script></body>')


@pytest.mark.slow
def test_chromium_loads_every_image(built):
    browser = _chromium()
    if browser is None:
        unavailable("chromium is not installed")
    out, _ = built
    text = (out / "index.html").read_text(encoding="utf-8")
    n_img = text.count("<img ")
    check = out / "_check.html"
    broken = out / "_broken.html"
    try:
        check.write_text(text.replace("</body>", CHECK), encoding="utf-8")
        assert _loaded(browser, check) == (n_img, n_img)
        # the check can fail: a page with one missing image is caught
        first = re.search(r'<img src="([^"]+)"', text).group(1)
        broken.write_text(text.replace(first, "img/missing.png").replace("</body>", CHECK), encoding="utf-8")
        assert _loaded(browser, broken) == (n_img - 1, n_img)
    finally:
        check.unlink(missing_ok=True)
        broken.unlink(missing_ok=True)


def test_bad_source_cli(tmp_path, capsys):
    from brdfactor.cli.main import main

    for argv in (["report", "no-such-material", "-o"], ["report", "satin", "--methods", "nope", "-o"]):
        out = tmp_path / "rep"
        assert main(argv + [str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("brdfactor report: error:")
        assert not out.exists() and list(tmp_path.iterdir()) == []


def test_failure_leaves_old_page_then_replaces_it(tmp_path, monkeypatch):
    out = tmp_path / "rep"
    (out / "img").mkdir(parents=True)
    (out / "index.html").write_text("old page")
    (out / "report.json").write_text("{}")  # an earlier report (a folder without one is refused)

    def boom(*a, **k):
        raise RuntimeError("drawing failed")

    monkeypatch.setattr(figures, "plot_slices", boom)
    with pytest.raises(RuntimeError, match="drawing failed"):
        report.build_report(["lambert"], out, **{**QUICK, "methods": "svd1", "lams": (), "resolutions": ()})
    assert (out / "index.html").read_text() == "old page"
    assert list((out / "img").iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # the temporary folder is gone
    monkeypatch.undo()
    report.build_report(["lambert"], out, **{**QUICK, "methods": "svd1", "do_sweeps": False})
    page = _parse(out / "index.html")
    assert len(page.imgs) == 2 and all((out / s).is_file() for s in page.imgs)  # slices, sphere
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_slice_directions():
    for ti in figures.THETA_I:
        for phi in (0.0, 90.0):
            wi, wo = figures.slice_directions(ti, np.array([ti, -40.0, 0.0]), phi)
            assert np.allclose(np.linalg.norm(wi, axis=1), 1, atol=TOL["direction"])
            assert np.allclose(np.linalg.norm(wo, axis=1), 1, atol=TOL["direction"])
            mirror = np.array([-wi[0, 0], -wi[0, 1], wi[0, 2]])
            assert np.allclose(wo[0], mirror, atol=TOL["direction"])  # θo = θi is the mirror direction
            assert np.allclose(wo[2], [0, 0, 1], atol=TOL["direction"])
            # in the plane of azimuth φ
            in_plane = [np.cos(np.radians(phi)), np.sin(np.radians(phi)), 0.0]
            assert abs(np.cross(wi[0], wo[1]) @ in_plane) < TOL["direction"]


def test_render_rows_match_image_metrics():
    """The report's renders give the same PSNR / ꟻLIP as evaluate.image_metrics (two paths)."""
    import importlib

    from brdfactor import open_source
    from brdfactor.evaluation import get_method

    ev = importlib.import_module("brdfactor.evaluation.evaluate")
    src = open_source("lambert")
    model = get_method("normalized").fit(src)
    cam, lights = ev.scene(40)
    gb, _note = ev.gbuffer("sphere", 40)
    ex, rows = report.render_rows(gb, cam, lights, src, {"normalized": model})
    (name, im, err, m), = rows
    ref = ev.image_metrics(src, model, ("sphere",), 40)["sphere"]
    assert name == "normalized" and im.shape == ex.shape == (40, 40, 3) and err.shape == (40, 40, 3)
    assert m["psnr"] == pytest.approx(ref["psnr"], rel=TOL["roundtrip"])
    assert m["flip"] == pytest.approx(ref["flip"], rel=TOL["roundtrip"])
    assert np.all(err[~gb.mask] == err[0, 0])  # background: zero error colour


def test_figures_content():
    import matplotlib.pyplot as plt

    from brdfactor import open_source

    lam = open_source("lambert")
    fig = figures.plot_slices(lam, {"same": lam})
    assert len(fig.axes) == len(figures.THETA_I)  # isotropic: one row
    f0 = lam.eval(np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, 1.0]]))[0] @ figures.LUMA
    for ax in fig.axes:
        exact, same = ax.get_lines()[:2]
        assert exact.get_label() == "exact" and same.get_label() == "same"
        assert np.allclose(exact.get_ydata(), f0, rtol=TOL["model_exact"])
        assert np.array_equal(exact.get_ydata(), same.get_ydata())
    plt.close(fig)
    satin = open_source("satin")
    fig = figures.plot_slices(satin, {})
    assert len(fig.axes) == 2 * len(figures.THETA_I)  # anisotropic: φ = 0° and 90°
    plt.close(fig)
    img = np.zeros((8, 8, 3))
    err = np.zeros((8, 8, 3), np.uint8)
    fig = figures.plot_renders(img, [("a", img, err, {"psnr": 30.0, "flip": 0.1}), ("b", img, err, {})],
                               label="measured")
    assert [ax.get_title() for ax in fig.axes] == ["measured", "a", "ꟻLIP error (0…1)"] + \
        ["measured", "b", "ꟻLIP error (0…1)"]
    assert "PSNR 30.00 dB" in fig.axes[0].get_ylabel()
    plt.close(fig)


def test_cli_report(tmp_path, capsys):
    from brdfactor.cli.main import main

    out = tmp_path / "r"
    rc = main(["report", "lambert", "-o", str(out), "--methods", "normalized", "--size", "32",
               "--no-sweeps", "--no-gpu", "--quiet", "--validation", "500"])
    assert rc == 0
    assert f"{out / 'index.html'}: 1 material(s), 1 method(s)" in capsys.readouterr().out
    data = json.loads((out / "report.json").read_text())
    assert list(data["materials"][0]["methods"]) == ["normalized"]
    assert data["provenance"]["image size"] == "32×32"
    assert len(_parse(out / "index.html").imgs) == 2  # slices, sphere (no homomorphic fit: no maps)


def test_report_includes_best_and_alpha_swatches(built):
    """``best`` is among the default methods; α of every homomorphic fit is a colour swatch
    (α over its largest channel, sRGB) with its values, and a baseline's α cell is empty."""
    assert "best" in report.REPORT_METHODS
    out, res = built
    text = (out / "index.html").read_text(encoding="utf-8")
    methods = res["materials"][0]["methods"]
    assert ">best</td>" in text
    page = _parse(out / "index.html")
    body = {r[0][0]: r for r in page.rows[1:]}
    for name in ("paper", "best"):
        alpha = methods[name]["alpha"]
        assert len(alpha) == 3 and all(a > 0 for a in alpha)
        assert body[name][-1][2] == "alpha" and f"{alpha[0]:.4g}" in body[name][-1][0]
    assert "alpha" not in methods["svd1"] and body["svd1"][-1][0] == "—"
    swatches = re.findall(r'<span class="swatch" style="background:(#[0-9a-f]{6})"', text)
    assert len(swatches) == 2


def test_alpha_cell_colour():
    from brdfactor.plot.factors import alpha_swatch

    assert report.alpha_cell(None) == "—"
    assert 'background:#ffffff' in report.alpha_cell([2.0, 2.0, 2.0])  # grey α: white swatch
    cell = report.alpha_cell([1.0, 0.5, 0.0])
    assert 'background:#ffbc00' in cell and "1 / 0.5 / 0" in cell
    np.testing.assert_allclose(alpha_swatch([4.0, 0.0, 4.0]), [1.0, 0.0, 1.0])


def test_venus_figure_is_cropped_to_the_statue():
    import matplotlib.pyplot as plt

    mask = np.zeros((400, 400), bool)
    mask[40:360, 170:230] = True  # a slim, tall figure
    rows_, cols_ = figures.mask_box(mask, margin=0.0)
    assert (rows_.start, rows_.stop, cols_.start, cols_.stop) == (40, 360, 170, 230)
    assert figures.mask_box(np.zeros((4, 4), bool)) == (slice(None), slice(None))
    img = np.zeros((400, 400, 3))
    err = np.zeros((400, 400, 3), np.uint8)
    fig = figures.plot_renders(img, [("a", img, err, {})], crop=mask)
    shown = fig.axes[0].images[0].get_array()
    assert shown.shape[:2] == (320 + 2 * 16, 60 + 2 * 16)  # the box and a 4 % margin
    # drawn large: about one figure pixel per image pixel (at 100 dpi), taller than wide
    assert fig.get_figheight() * 100 >= 320 and fig.get_figheight() > fig.get_figwidth()
    plt.close(fig)


def test_report_embeds_the_error_vs_storage_figure_of_bench_storage(tmp_path, capsys):
    """``report --storage JSON`` draws the `bench storage` records (log-log, per source) into the
    page; a file that is not such a result is one clear error and nothing is written."""
    from brdfactor.cli.main import main

    recs = [{"source": "ggx", "method": m, "budget": b, "storage_bytes": b, "log_rmse": e / b ** 0.5}
            for m, e in (("best", 1.0), ("nmf-hd", 4.0)) for b in (256, 1024, 4096)]
    recs.append({"source": "ggx", "method": "ggx2", "budget": None, "storage_bytes": 56, "log_rmse": 0.3})
    good = tmp_path / "storage.json"
    good.write_text(json.dumps({"records": recs}))
    out = tmp_path / "r"
    rc = main(["report", "lambert", "-o", str(out), "--methods", "normalized", "--size", "32", "--no-sweeps",
               "--no-gpu", "--quiet", "--validation", "500", "--storage", str(good)])
    assert rc == 0
    page = _parse(out / "index.html")
    assert report.STORAGE_FIGURE in page.imgs and (out / report.STORAGE_FIGURE).stat().st_size > 1000
    assert "Error vs storage" in (out / "index.html").read_text(encoding="utf-8")
    bad = tmp_path / "bad.json"
    for text in ('{"records": [{"source": "ggx", "method": "best", "storage_bytes": 0, "log_rmse": 1}]}',
                 '{"records": []}', "[1, 2", '{"records": [{"source": "x", "method": "best", '
                                            '"storage_bytes": 9, "log_rmse": NaN}]}'):
        bad.write_text(text)
        capsys.readouterr()
        rc = main(["report", "lambert", "-o", str(tmp_path / "r2"), "--no-gpu", "--quiet", "--storage", str(bad)])
        err = capsys.readouterr().err
        assert rc != 0 and str(bad) in err and "Traceback" not in err
        assert not (tmp_path / "r2").exists()
