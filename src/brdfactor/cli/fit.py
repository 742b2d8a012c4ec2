"""``brdfactor fit SOURCE -o FILE``: homomorphic factorization of a BRDF into texture maps.

The options are the fields of :class:`~brdfactor.factor.config.FitConfig` (help texts and
valid choices come from it and from the registries), so they cannot go stale.
"""
from __future__ import annotations

import argparse

from ..api import fit, fit_auto
from ..errors import InputError
from ..factor.auto import DEFAULT_BUDGET, candidate_table
from ..factor.config import FitConfig, cli_options
from ..factor.io import save

#: the options that --auto chooses (giving one with --auto is an error)
AUTO_CHOOSES = ("layout", "map", "resolution", "lam", "kd")

EXAMPLES = """\
examples:
  brdfactor fit satin -o satin.bfac --resolution 32 --lam 0.1
  brdfactor fit ../shared/data/curet/abrdf.dat#5 -o leather.bfac --layout hd --lam auto --cv 5
  brdfactor fit ggx:alpha=0.2 -o ggx.bfac --interpolation linear --refine 2
  brdfactor fit ../shared/data/merl-nbrdf/gold-paint.h5 -o gold.bfac --auto --budget 6204
  brdfactor fit ../shared/data/merl-nbrdf/chrome.h5 -o chrome.bfac --layout pqpd+pqpd --map polar,polar_sqrt,polar,polar,polar_sqrt,polar --resolution 128 --kd
"""


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def register(sub):
    p = sub.add_parser(
        "fit", help="factor a BRDF into positive texture maps (McCool, Ang & Ahmad 2001)",
        description="Fit f(wi, wo) ~ alpha * prod_j T_j(pi_j(wi, wo)) by least squares in log space "
                    "(smoothness-regularised), and save the factored BRDF. Measured sources are fitted "
                    "to their measurements; analytic ones to random direction pairs.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", help="file, PATH#MEMBER, or MODEL:param=value,...")
    p.add_argument("-o", "--output", "--out", dest="output", required=True, metavar="FILE",
                   help="output factor file (.bfac)")
    for f, meta in cli_options():
        choices = meta["choices"]() if meta["choices"] else None
        default = "auto by --refine" if f.name == "interpolation" else f.default
        text = meta["help"]
        metavar = meta["metavar"] or ("{" + ",".join(choices) + "}" if choices else f.name.upper())
        if choices and meta["metavar"]:
            text += f"; one of: {', '.join(choices)}"
        if default is not None:
            text += f" (default {default})"
        if meta.get("flag"):
            p.add_argument(_flag(f.name), dest=f.name, action="store_const", const="on", default=None, help=meta["help"])
            continue
        # parsed (and validated) by FitConfig in run(): errors are one clean line, exit 2
        p.add_argument(_flag(f.name), dest=f.name, default=None, metavar=metavar, help=text)
    p.add_argument("--auto", action="store_true",
                   help="choose layout, maps, resolutions, kd and lambda by held-out error within --budget "
                        "(prints the candidates' errors); the model the evaluation calls best")
    p.add_argument("--budget", default=None, metavar="BYTES",
                   help=f"8-bit storage the --auto model may take, in bytes (default {DEFAULT_BUDGET}: the "
                        "paper's 2x32x32 maps)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def parse_budget(text) -> int:
    """``--budget`` text -> bytes (a positive integer)."""
    try:
        value = int(str(text).strip())
    except ValueError:
        raise InputError(f"--budget must be a number of bytes, got {text!r}") from None
    if value <= 0:
        raise InputError(f"--budget must be > 0 bytes, got {text!r}")
    return value


def config_from_args(args) -> FitConfig:
    """The :class:`FitConfig` of parsed ``brdfactor fit`` arguments (unset options: defaults)."""
    given = {}
    for f, meta in cli_options():
        text = getattr(args, f.name, None)
        if text is not None:
            given[f.name] = meta["parse"](text)
    return FitConfig(**given)


def _pairs(r) -> str:
    return f", {r.pairs}" if getattr(r, "pairs", None) else ""


def summary(fac) -> str:
    """Human-readable summary of a fit's :class:`~brdfactor.factor.report.FitReport`."""
    r = fac.report
    names = fac.layout.texture_names
    sizes = ", ".join(f"{nm} {h}x{w}" for nm, (h, w) in zip(names, r.resolutions))
    lines = [f"{r.source}: layout {r.layout} ({sizes}), map {', '.join(sorted(set(r.maps)))}, "
             f"lambda {r.lam:.3g}, solver {r.solver}, {r.samples} samples ({r.origin}{_pairs(r)}), weights {r.weights}, "
             f"interpolation {r.interpolation} ({fac.storage_8bit} at 8 bits)"]
    ic = r.invalid_counts
    lines.append(f"  invalid values: {ic.get('invalid_total', 0)} (nan {ic.get('nan', 0)}, negative "
                 f"{ic.get('negative', 0)}, zero {ic.get('zero', 0)}) -> {r.invalid}")
    if ic.get("below_horizon_dropped"):
        lines.append(f"  rows below the horizon without a value: {ic['below_horizon_dropped']} (dropped by the reader)")
    for where in ("fit", "validation"):
        e = r.errors.get(where)
        if not e:
            continue
        for q in ("float", "8bit"):
            if q in e:
                x = e[q]
                trim = f" (trimmed {x['rel_rms_trim']:.4g})" if "rel_rms_trim" in x else ""
                lines.append(f"  {where:10s} {q:6s}: rel RMS {x['rel_rms']:.4g}{trim}  log RMSE {x['log_rmse']:.4g}"
                             f"  cos RMSE {x.get('cos_rmse', float('nan')):.4g}  max rel {x['max_rel']:.4g}")
        if "kind" in e:
            lines.append(f"  ({where}: {e['kind']})")
    s, t = r.solve, r.times
    lines.append(f"  solve: iterations {s.get('iterations')}, residual "
                 f"{', '.join(f'{v:.2g}' for v in s.get('residual', []))}, converged {s.get('converged')}")
    if r.refine:
        objective = s.get("info", {}).get("gauss_newton", {}).get("objective", [])
        lines.append(f"  Gauss-Newton refinement: {r.refine} step(s), objective per channel "
                     f"{[round(o[-1], 6) for o in objective]}")
    lines.append(f"  time: samples {t.get('samples_s', 0):.2f} s, solve {t.get('solve_s', 0):.2f} s, "
                 f"total {t.get('total_s', 0):.2f} s")
    for k, row in enumerate(fac.alphas):
        term = f" of term {k + 1}" if len(fac.alphas) > 1 else ""
        lines.append(f"  alpha{term} (RGB): {', '.join(f'{a:.6g}' for a in row)}")
    if fac.has_kd:
        lines.append(f"  kd (RGB): {', '.join(f'{a:.6g}' for a in fac.kd)}")
    return "\n".join(lines)


#: validation errors above which the summary suggests the options that usually help
POOR_FIT = {"rel_rms": 0.3, "log_rmse": 0.3}


def advice(fac) -> str | None:
    """A hint when the fit's validation error is poor: which options usually lower it."""
    val = (fac.report.errors.get("validation") or {}).get("8bit") or \
        (fac.report.errors.get("validation") or {}).get("float")
    if not val or not any(val.get(k, 0) > v for k, v in POOR_FIT.items()):
        return None
    r, tips = fac.report, []
    if "auto" not in fac.meta:
        tips.append(f"--auto (the representation of least held-out error within {DEFAULT_BUDGET} B: kd, polar "
                    "maps, sums of products)")
    if r.lam_requested != "auto":
        tips.append("--lam auto (λ by cross-validation)")
    if r.layout == "pqp" and r.origin != "random pairs":
        tips.append("--layout hd (half/difference: often better on isotropic measured data)")
    if max(max(hw) for hw in r.resolutions) < 64:
        tips.append("--resolution 64")
    if r.interpolation == "linear":
        tips.append("--interpolation log")
    what = ", ".join(f"{k.replace('_', ' ')} {val[k]:.3g}" for k in POOR_FIT if k in val)
    return (f"note: the validation error is high ({what})" +
            (f"; options that often help: {'; '.join(tips)}" if tips else ""))


def run(args) -> int:
    config = config_from_args(args)
    if args.budget is not None and not args.auto:
        raise InputError("--budget is the storage limit of --auto; add --auto")
    if args.auto:
        given = [f"--{name}" for name in AUTO_CHOOSES if getattr(args, name, None) is not None]
        if given:
            raise InputError(f"--auto chooses {', '.join(AUTO_CHOOSES)}; drop {', '.join(given)}")
        budget = DEFAULT_BUDGET if args.budget is None else parse_budget(args.budget)
        fac = fit_auto(args.source, config, budget=budget, progress=not args.no_progress)
    else:
        fac = fit(args.source, config, progress=not args.no_progress)
    path = save(fac, args.output)
    if args.auto:
        print(f"fit --auto within {fac.meta['auto']['budget']} B:")
        print(candidate_table(fac.meta["auto"]))
    print(summary(fac))
    hint = advice(fac)
    if hint:
        print(hint)
    note = fac.report.solve.get("info", {}).get("memory_fallback")
    if note:
        print(f"note: {note}")
    print(f"wrote {path}")
    return 0
