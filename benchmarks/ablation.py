"""The res-happo ablation: each ingredient turned off, over seeds, scored under the held-out
protocol, with learning curves.

    python benchmarks/ablation.py --runs runs/ablation-ft --scenario far-target \\
        --out docs/results/learning/ablation-far-target

Reads RUNS/VARIANT-sSEED/ (metrics.csv, best.pt; made by ``swarm-isac train ... --hp
eval_every=K``), evaluates each best.pt on the held-out seeds, and writes OUT/results.csv
(one row per run; a run with no validation at <= 1 % violations has no best.pt and is
scored at its last checkpoint.pt), OUT/summary.md (the table), OUT/curves.png (validation
trace(PCRB) per episode: mean over seeds, band = min..max; approach-zf and hover-zf as
lines) and OUT/runs/VARIANT-sSEED.csv (the metrics).
"""

from __future__ import annotations

import argparse
import csv
import shutil
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from swarm_isac.config import load_config  # noqa: E402
from swarm_isac.experiments.heldout import evaluate_heldout  # noqa: E402

VARIANTS = {
    "full": "res-happo: residual on approach-zf, geometry observation",
    "paper-obs": "res-happo, the paper's observation (no geometry features)",
    "hover-ref": "res-happo, residual on hover-zf instead of approach-zf",
    "nqr": "no residual: the paper's nqr (Kronecker BS actor, curriculum)",
}


def validation_curve(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(episodes, validation mean trace(PCRB)) of a run's metrics.csv."""
    rows = [r for r in csv.DictReader(path.open()) if r["val_pcrb_trace"] != "nan"]
    return (np.array([int(r["episode"]) for r in rows]),
            np.array([float(r["val_pcrb_trace"]) for r in rows]))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=Path, default=Path("runs/ablation-ft"))
    parser.add_argument("--scenario", default="far-target")
    parser.add_argument("--n-uavs", type=int, default=2)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--out", type=Path, default=Path("docs/results/learning/ablation"))
    args = parser.parse_args()
    cfg = load_config(None, [f"n_uavs={args.n_uavs}"], scenario=args.scenario)
    (args.out / "runs").mkdir(parents=True, exist_ok=True)

    results = []
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for variant in args.variants:
        curves = []
        for seed in args.seeds:
            run = args.runs / f"{variant}-s{seed}"
            best = run / "best.pt"  # absent when no validation kept violations <= 1 %
            chosen = best if best.is_file() else run / "checkpoint.pt"
            s = evaluate_heldout(str(chosen), cfg)
            results.append({"variant": variant, "seed": seed, "checkpoint": chosen.name,
                            "mean_pcrb_trace": s["mean_pcrb_trace"],
                            "violation_rate": s["violation_rate"],
                            "mean_return": s["mean_return"]})  # fmt: skip
            shutil.copy(run / "metrics.csv", args.out / "runs" / f"{variant}-s{seed}.csv")
            curves.append(validation_curve(run / "metrics.csv"))
        episodes = curves[0][0]
        values = np.stack([c[1][: len(episodes)] for c in curves])
        ax.plot(episodes, values.mean(0), label=variant)
        ax.fill_between(episodes, values.min(0), values.max(0), alpha=0.2)
    for name, style in (("approach-zf", "k--"), ("hover-zf", "k:")):
        trace = evaluate_heldout(name, cfg)["mean_pcrb_trace"]
        ax.axhline(trace, color="k", ls=style[1:], lw=1, label=f"{name} (held-out)")
    ax.set_yscale("log")
    ax.set_xlabel("training episode")
    ax.set_ylabel("validation mean trace(PCRB)")
    ax.set_title(f"res-happo ablation, {args.scenario}, N = {args.n_uavs}, seeds {args.seeds}")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "curves.png", dpi=120)

    with (args.out / "results.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(results[0]))
        writer.writeheader()
        writer.writerows(results)
    lines = [
        f"Held-out evaluation (20 episodes, seeds 10000..10019) of each run's best.pt, "
        f"{args.scenario}, N = {args.n_uavs}; mean over seeds {args.seeds} (per seed).",
        "",
        "| variant | what is off | mean trace(PCRB) | per seed | violations | mean return |"
        " checkpoints |",
        "|---|---|---|---|---|---|---|",
    ]
    for variant in args.variants:
        rows = [r for r in results if r["variant"] == variant]
        traces = [r["mean_pcrb_trace"] for r in rows]
        lines.append(
            f"| {variant} | {VARIANTS.get(variant, '')} | {np.mean(traces):.4g} | "
            f"{', '.join(f'{t:.4g}' for t in traces)} | "
            f"{np.mean([r['violation_rate'] for r in rows]):.2%} | "
            f"{np.mean([r['mean_return'] for r in rows]):.4g} | "
            f"{', '.join(r['checkpoint'] for r in rows)} |"
        )
    (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
