"""``brdfactor fit SOURCE -o FILE``: homomorphic factorization of a BRDF into texture maps."""
from __future__ import annotations


def register(sub):
    p = sub.add_parser(
        "fit", help="factor a BRDF into positive texture maps (McCool, Ang & Ahmad 2001)",
        description="Fit f(wi, wo) ~ alpha * prod_j T_j(pi_j(wi, wo)) by least squares in log space "
                    "(smoothness-regularised), and save the factored BRDF. Measured sources are fitted "
                    "to their measurements; analytic ones to random direction pairs.")
    p.add_argument("source", help="file, PATH#MEMBER, or MODEL:param=value,...")
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="output factor file (.bfac)")
    p.add_argument("--layout", default="pqp", help="factor layout: pqp (default), pqr, hd, pqpd, pp")
    p.add_argument("--map", default="parabolic", help="hemisphere map: parabolic (default), concentric, "
                                                       "orthographic; NAME:shrink=S")
    p.add_argument("--resolution", default="32", metavar="R[,R2...]",
                   help="texture size (square), or one per texture separated by commas (default 32)")
    p.add_argument("--lam", default="0.1", metavar="LAM|auto",
                   help="dimensionless smoothness weight, or 'auto' for CV selection (default 0.1)")
    p.add_argument("--solver", default="fast", help="fast (default), qmr (the paper's), lsmr")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="fit N random direction pairs evaluated from the source "
                        "(default: the measurements, or 200000 pairs for analytic sources)")
    p.add_argument("--weights", default="uniform", help="uniform (default), solid-angle, cosine")
    p.add_argument("--cv", type=int, default=None, metavar="K", help="report K-fold cross-validation errors")
    p.add_argument("--seed", type=int, default=0, help="random seed (same seed, same output)")
    p.add_argument("--invalid", default="mask", help="mask (default) or floor zero/negative/NaN values")
    p.add_argument("--validation", type=int, default=100_000, metavar="N",
                   help="fresh random pairs for the validation error (0: none)")
    p.add_argument("--interpolation", choices=["log", "linear"], default=None,
                   help="lookup interpolation of the model: log (default; geometric, exactly the model "
                        "the linear system solves, stored as log8 textures) or linear (the 2001 paper's "
                        "filtering of texel values, stored as unorm8; the default with --refine)")
    p.add_argument("--refine", type=int, default=0, metavar="K",
                   help="with --interpolation linear: Gauss-Newton steps fitting the product of linear "
                        "lookups instead of the log-linear surrogate (2 is usually enough)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def _resolution(text: str):
    from ..errors import InputError

    try:
        vals = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise InputError(f"--resolution must be integers, got {text!r}") from None
    if not vals or any(v < 2 for v in vals):
        raise InputError(f"--resolution must be >= 2, got {text!r}")
    return vals[0] if len(vals) == 1 else vals


def _lam(text: str):
    from ..errors import InputError

    if text == "auto":
        return "auto"
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"--lam must be a number or 'auto', got {text!r}") from None
    if not v >= 0:
        raise InputError(f"--lam must be >= 0, got {text!r}")
    return v


def summary(fac) -> str:
    """Human-readable summary of a fit's meta."""
    m = fac.meta
    err = m.get("errors", {})
    names = fac.layout.texture_names
    sizes = ", ".join(f"{nm} {r[0]}x{r[1]}" for nm, r in zip(names, m.get("resolutions", [])))
    maps = sorted(set(m.get("maps", [])))
    lines = [f"{m.get('source')}: layout {m.get('layout')} ({sizes}), map {', '.join(maps)}, "
             f"lambda {m.get('lam'):.3g}, solver {m.get('solver')}, {m.get('samples')} samples "
             f"({m.get('origin')}), weights {m.get('weights')}, interpolation "
             f"{m.get('interpolation', fac.interpolation)} ({fac.storage_8bit} at 8 bits)"]
    ic = m.get("invalid_counts", {})
    lines.append(f"  invalid values: {ic.get('invalid_total', 0)} (nan {ic.get('nan', 0)}, negative "
                 f"{ic.get('negative', 0)}, zero {ic.get('zero', 0)}) -> {m.get('invalid')}")
    for where in ("fit", "validation"):
        e = err.get(where)
        if not e:
            continue
        for q in ("float", "8bit"):
            if q in e:
                x = e[q]
                lines.append(f"  {where:10s} {q:6s}: rel RMS {x['rel_rms']:.4g}  log RMSE {x['log_rmse']:.4g}"
                             f"  cos RMSE {x.get('cos_rmse', float('nan')):.4g}  max rel {x['max_rel']:.4g}")
        if "kind" in e:
            lines.append(f"  ({where}: {e['kind']})")
    s = m.get("solve", {})
    t = m.get("times", {})
    lines.append(f"  solve: iterations {s.get('iterations')}, residual "
                 f"{', '.join(f'{r:.2g}' for r in s.get('residual', []))}, converged {s.get('converged')}")
    if m.get("refine"):
        lines.append(f"  Gauss-Newton refinement: {m['refine']} step(s), objective per channel "
                     f"{[round(o[-1], 6) for o in s.get('info', {}).get('gauss_newton', {}).get('objective', [])]}")
    lines.append(f"  time: samples {t.get('samples_s', 0):.2f} s, solve {t.get('solve_s', 0):.2f} s, "
                 f"total {t.get('total_s', 0):.2f} s")
    lines.append(f"  alpha (RGB): {', '.join(f'{a:.6g}' for a in fac.alpha)}")
    return "\n".join(lines)


def run(args) -> int:
    from ..factor.fit import fit
    from ..factor.io import save

    fac = fit(args.source, layout=args.layout, map=args.map, resolution=_resolution(args.resolution),
              lam=_lam(args.lam), solver=args.solver, samples=args.samples, weights=args.weights,
              cv=args.cv, seed=args.seed, invalid=args.invalid, validation=args.validation,
              refine=args.refine, interpolation=args.interpolation, progress=not args.no_progress)
    path = save(fac, args.output)
    print(summary(fac))
    print(f"wrote {path}")
    return 0
