"""What each experiment writes from its runs' results: data (CSV), figure (PNG), summary.

Learning curves are the mean over seeds with a 95 % band (Student t over seeds) of each run's
training metric, smoothed by a trailing mean over ``SMOOTH`` episodes. Final scores are each
run's held-out evaluation (20 episodes, seeds 10000..10019). Seeds are the unit of every
statistic of a learned method, since a run is bit-exact only on the machine that made it and
another machine draws other seeds' worth of outcomes: its mean over seeds comes with a 95 %
cluster-bootstrap interval (seeds resampled whole, each with its 20 episodes: BCa over the
per-seed means), its median over seeds with the distribution-free order-statistic interval,
and an ordering of two methods with a one-sided Mann-Whitney U test over their seeds and the
bootstrap probability that a fresh draw of as many seeds keeps the order of the medians. A
policy that needs no training is one run, with the 95 % BCa bootstrap interval over its 20
episodes.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

from swarm_isac.experiments.runs import RunResult  # noqa: E402

SMOOTH = 10
"""Episodes in the trailing mean applied to each run's curve before averaging over seeds."""
CONVERGED = 0.1
"""A curve has converged at the first episode after which its smoothed return stays within
this fraction of the final level's magnitude (mean of the last 20 episodes) below it."""


def trailing_mean(values: np.ndarray, window: int = SMOOTH) -> np.ndarray:
    """Mean of the last ``window`` values up to each index (fewer at the start); (E,)."""
    csum = np.cumsum(np.concatenate([[0.0], values]))
    idx = np.arange(1, values.size + 1)
    start = np.maximum(idx - window, 0)
    return (csum[idx] - csum[start]) / (idx - start)


def t_band(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over axis 0 with a 95 % Student-t interval; values (S, ...). One seed: no band."""
    mean = values.mean(axis=0)
    if values.shape[0] < 2:
        return mean, mean, mean
    half = stats.t.ppf(0.975, values.shape[0] - 1) * values.std(axis=0, ddof=1)
    half = half / np.sqrt(values.shape[0])
    return mean, mean - half, mean + half


def curves(results: Sequence[RunResult], column: str) -> tuple[np.ndarray, np.ndarray]:
    """(episodes (E,), smoothed ``column`` per run (S, E)) over the runs' common length."""
    length = min(len(r.metrics) for r in results)
    values = np.array([[row[column] for row in r.metrics[:length]] for r in results])
    return np.arange(1, length + 1), np.stack([trailing_mean(v) for v in values])


def convergence_episode(smoothed: np.ndarray, tail: int = 20) -> int | None:
    """First episode (1-based) from which ``smoothed`` (E,) stays within ``CONVERGED`` of the
    final level's magnitude (the mean of the last ``tail``), or None when that happens only
    inside those last ``tail`` episodes (no settled level within the run)."""
    final = float(smoothed[-tail:].mean())
    outside = np.nonzero(np.abs(smoothed - final) > CONVERGED * abs(final))[0]
    episode = 1 if outside.size == 0 else int(outside[-1]) + 2
    return None if episode > smoothed.size - tail else episode


def curve_band(smoothed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds of smoothed curves (S, E) with the 95 % Student-t band, clipped to the
    seeds' own range at each episode (a heavy-tailed metric's t band otherwise reaches
    values no run can take: positive returns, negative traces)."""
    mean, lo, hi = t_band(smoothed)
    return mean, np.maximum(lo, smoothed.min(axis=0)), np.minimum(hi, smoothed.max(axis=0))


INTERVALS = (
    "Intervals of learned methods treat seeds as the unit: the mean's is a 95 % cluster "
    "bootstrap (seeds resampled whole; BCa), the median's the distribution-free "
    "order-statistic interval (its coverage in the table); of policies without training: "
    "95 % BCa bootstrap over the 20 episodes."
)
BOOTSTRAP = 10_000
"""Resamples of every bootstrap; seeded, so a report is the same on every run."""


def seed_mean_interval(per_seed: np.ndarray) -> tuple[float, float]:
    """95 % cluster-bootstrap interval of the mean over seeds (S,): each seed's held-out
    episodes are resampled together, so the statistic is the mean of resampled per-seed
    means (BCa). One seed, or all equal: the value itself."""
    if per_seed.size < 2 or np.ptp(per_seed) == 0:
        return float(per_seed.mean()), float(per_seed.mean())
    res = stats.bootstrap((per_seed,), np.mean, n_resamples=BOOTSTRAP, method="BCa", random_state=0)
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def median_interval(per_seed: np.ndarray) -> tuple[float, float, float]:
    """Distribution-free interval of the median over seeds (S,): (x_(j), x_(S+1-j)) for the
    largest j whose coverage 1 - 2 P(Binomial(S, 1/2) < j) is at least 95 % (j = 1 below
    6 seeds, where even the range covers less). Returns (low, high, coverage)."""
    n = per_seed.size
    x = np.sort(per_seed)
    j = max(1, int(np.sum(stats.binom.cdf(np.arange(n + 1), n, 0.5) <= 0.025)))
    coverage = 1.0 - 2.0 * float(stats.binom.cdf(j - 1, n, 0.5))
    return float(x[j - 1]), float(x[n - j]), coverage


def order_holds(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Is ``a`` (S_a,) lower than ``b`` (S_b,) over seeds? (p, kept): the one-sided
    Mann-Whitney U p-value of a < b, and the bootstrap probability that fresh draws of
    S_a and S_b seeds give median(a) < median(b) again (1/2 for a tie)."""
    p = float(stats.mannwhitneyu(a, b, alternative="less").pvalue)
    rng = np.random.default_rng(0)
    ma = np.median(rng.choice(a, size=(BOOTSTRAP, a.size)), axis=1)
    mb = np.median(rng.choice(b, size=(BOOTSTRAP, b.size)), axis=1)
    kept = float(np.mean(ma < mb) + 0.5 * np.mean(ma == mb))
    return p, kept


ORDERING_RULE = (
    "(a claim holds when its rank test gives p < 0.05 and a fresh draw of as many seeds "
    "keeps the order of the medians with probability 0.95 or more):"
)


def ordering_table(groups: dict[str, np.ndarray], claims: Sequence[tuple[str, str]]) -> str:
    """Markdown table of ``claims`` (a, b): "a has a lower trace(PCRB) than b", judged over
    the seeds of ``groups`` (label -> per-seed traces; a method with fewer than 2 seeds is
    absent, and its claims are not judged)."""
    lines = [
        "| claim | medians | Mann-Whitney p (one-sided) | P(order kept on a fresh draw) | "
        "verdict |",
        "|---|---|---|---|---|",
    ]
    for a, b in claims:
        if a not in groups or b not in groups:
            lines.append(f"| {a} < {b} | | | | not judged: fewer than 2 seeds of one |")
            continue
        p, kept = order_holds(groups[a], groups[b])  # the reverse is kept 1 - kept
        reverse_p = float(stats.mannwhitneyu(groups[b], groups[a], alternative="less").pvalue)
        if p < 0.05 and kept >= 0.95:
            verdict = "holds"
        elif reverse_p < 0.05 and kept <= 0.05:
            verdict = "the reverse holds"
        else:
            verdict = "unsettled: another machine's draw could give either order"
        lines.append(
            f"| {a} < {b} | {_fmt(float(np.median(groups[a])))} vs "
            f"{_fmt(float(np.median(groups[b])))} | {p:.3g} | {kept:.2f} | {verdict} |"
        )
    return "\n".join(lines)


def score(results: Sequence[RunResult], name: str = "heldout") -> dict[str, float | list]:
    """Held-out scores of one configuration's runs: mean trace(PCRB) with its 95 % CI
    (cluster bootstrap over seeds; one run: its episodes' BCa interval), the median over
    seeds with its order-statistic interval, violation rate, return, the per-seed traces."""
    evals = [r.evals[name] for r in results]
    traces = np.array([e["mean_pcrb_trace"] for e in evals])
    if len(evals) == 1:
        lo, hi = evals[0]["mean_pcrb_trace_ci95"]
    else:
        lo, hi = seed_mean_interval(traces)
    m_lo, m_hi, coverage = median_interval(traces)
    return {
        "mean_pcrb_trace": float(traces.mean()),
        "ci_low": float(lo),
        "ci_high": float(hi),
        "violation_rate": float(np.mean([e["violation_rate"] for e in evals])),
        "mean_return": float(np.mean([e["mean_return"] for e in evals])),
        "seeds": len(evals),
        "median_of_seeds": float(np.median(traces)),
        "median_ci_low": m_lo,
        "median_ci_high": m_hi,
        "median_ci_coverage": coverage,
        "per_seed": [float(t) for t in traces],
    }


def seed_traces(rows: Sequence[tuple[str, dict]]) -> dict[str, np.ndarray]:
    """Label -> per-seed held-out traces, for the rows of ``score`` dicts with several seeds."""
    return {k: np.array(s["per_seed"]) for k, s in rows if s["seeds"] > 1}


def group(results: Sequence[RunResult], key: Callable[[RunResult], str]) -> dict[str, list]:
    """Results grouped by ``key`` in first-seen order."""
    out: dict[str, list[RunResult]] = {}
    for r in results:
        out.setdefault(key(r), []).append(r)
    return out


def by_method(r: RunResult) -> str:
    return r.spec.method


def setting(name: str) -> Callable[[RunResult], str]:
    """Group key: the value of ``name`` among the spec's system or training overrides (the
    default when the spec leaves it unset is given as ``default``)."""

    def key(r: RunResult) -> str:
        for item in (*r.spec.sets, *r.spec.hp):
            k, _, v = item.partition("=")
            if k == name:
                return v
        return "default"

    return key


def _episode(episode: int | None) -> str:
    return "none" if episode is None else str(episode)


def _fmt(x: float) -> str:
    return f"{x:.4g}"


def score_table(rows: Sequence[tuple[str, dict]], paper: dict[str, str] | None = None) -> str:
    """Markdown table of ``score`` dicts; ``paper``: the paper's number per row label."""
    head = (
        "| configuration | seeds | mean trace(PCRB) [95 % CI] | median of seeds [CI, coverage] "
        "| per seed | violations | mean return |"
    )
    sep = "|---|---|---|---|---|---|---|"
    if paper is not None:
        head, sep = head + " paper |", sep + "---|"
    lines = [head, sep]
    for label, s in rows:
        median = _fmt(s["median_of_seeds"])
        if s["seeds"] > 1:
            median += (
                f" [{_fmt(s['median_ci_low'])}, {_fmt(s['median_ci_high'])}, "
                f"{s['median_ci_coverage']:.0%}]"
            )
        line = (
            f"| {label} | {s['seeds']} | {_fmt(s['mean_pcrb_trace'])} [{_fmt(s['ci_low'])}, "
            f"{_fmt(s['ci_high'])}] | {median} | "
            f"{', '.join(_fmt(t) for t in s['per_seed'])} | "
            f"{s['violation_rate']:.2%} | {_fmt(s['mean_return'])} |"
        )
        if paper is not None:
            line += f" {paper.get(label, '')} |"
        lines.append(line)
    return "\n".join(lines)


def write_rows(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def write_scores(path: Path, rows: Sequence[tuple[str, dict]]) -> None:
    """``score`` dicts by configuration label, one CSV row each (per-seed values left out)."""
    write_rows(
        path,
        [{"configuration": k, **{a: b for a, b in s.items() if a != "per_seed"}} for k, s in rows],
    )


def curve_rows(groups: dict[str, list[RunResult]], columns: Sequence[str]) -> list[dict]:
    """Long-format learning-curve data: one row per configuration, column and episode."""
    rows = []
    for label, runs in groups.items():
        for column in columns:
            episodes, smoothed = curves(runs, column)
            mean, lo, hi = curve_band(smoothed)
            raw = np.array([[row[column] for row in r.metrics[: episodes.size]] for r in runs])
            for i, ep in enumerate(episodes):
                rows.append(
                    {
                        "configuration": label,
                        "metric": column,
                        "episode": int(ep),
                        "raw_mean": float(raw[:, i].mean()),
                        "smoothed_mean": mean[i],
                        "band_low": lo[i],
                        "band_high": hi[i],
                        "seeds": len(runs),
                    }
                )
    return rows


def plot_curves(
    ax,
    groups: dict[str, list[RunResult]],
    column: str,
    references: dict[str, float] | None = None,
    log: bool = False,
) -> None:
    """Mean over seeds of each group's smoothed ``column`` with its 95 % band; references:
    label -> held-out value, drawn as horizontal lines."""
    top = -np.inf
    for label, runs in groups.items():
        episodes, smoothed = curves(runs, column)
        mean, lo, hi = curve_band(smoothed)
        (line,) = ax.plot(episodes, mean, lw=1.6, label=f"{label} ({len(runs)} seeds)")
        ax.fill_between(episodes, lo, hi, color=line.get_color(), alpha=0.2)
        top = max(top, float(hi.max()))
    for i, (label, value) in enumerate((references or {}).items()):
        ax.axhline(value, color=f"C{(i + len(groups)) % 10}", ls="--", lw=1.2, label=label)
        top = max(top, value)
    if log and column == "return":
        ax.set_yscale("symlog")
        if top < 0:  # returns are negative: no empty decades above the highest curve
            ax.set_ylim(top=top / 2)
    elif log:
        ax.set_yscale("log")
    ax.set_xlabel("training episode")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


Panel = tuple[str, str, str, "dict[str, float] | None"]
"""One learning-curve panel: (metrics column, y label, title, references or None)."""


def plot_panels(groups: dict[str, list[RunResult]], panels: Sequence[Panel], path: Path) -> None:
    """One ``plot_curves`` panel per entry, side by side, saved to ``path``; the violation
    rate on a linear axis, the rest on a logarithmic one."""
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 4.5), squeeze=False)
    for ax, (column, ylabel, title, refs) in zip(axes[0], panels, strict=True):
        plot_curves(ax, groups, column, refs, log=column != "violation_rate")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
    save(fig, path)


def held_out(refs: dict[str, dict], key: str) -> dict[str, float]:
    """Reference lines: label -> the reference's held-out ``key``."""
    return {f"{k} (held-out)": v[key] for k, v in refs.items()}


def return_panel(title: str, refs: dict[str, dict] | None = None) -> Panel:
    lines = None if refs is None else held_out(refs, "mean_return")
    return ("return", "training return (smoothed)", title, lines)


def pcrb_panel(title: str, refs: dict[str, dict] | None = None) -> Panel:
    lines = None if refs is None else held_out(refs, "mean_pcrb_trace")
    return ("pcrb_trace", "mean trace(PCRB) of the episode (smoothed)", title, lines)


def save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


LEVEL_NOTE = (
    "c-happo, nkr and nqr train with the curriculum: their training returns are at the "
    "curriculum level reached (level 0 is the reduced grading set R_1), so they are not on "
    "the same scale as happo's and ncl's."
)


def swept(results: list[RunResult], name: str, default: str, prefix: str) -> dict:
    """The trained runs grouped by the value of setting ``name`` (``default`` where a spec
    leaves it unset), labelled ``prefix`` + value."""
    groups = group([r for r in results if r.spec.trains], setting(name))
    return {f"{prefix}{default if k == 'default' else k}": v for k, v in groups.items()}


def report_rank(results: list[RunResult], out: Path) -> str:
    groups = swept(results, "kronecker_rank", "2", "r = ")
    write_rows(out / "curves.csv", curve_rows(groups, ["return", "pcrb_trace"]))
    plot_panels(
        groups,
        [return_panel("C-HAPPO, Kronecker rank r (Fig. KRCurve)")],
        out / "rank.png",
    )
    rows = [(k, score(v)) for k, v in groups.items()]
    finals = _final_returns(groups)
    return "\n\n".join(
        [
            score_table(rows),
            "Training return over the last 20 episodes (mean over seeds): "
            + ", ".join(f"{k}: {_fmt(v)}" for k, v in finals.items())
            + ".",
            LEVEL_NOTE,
        ]
    )


def _final_returns(groups: dict[str, list[RunResult]], column: str = "return") -> dict:
    return {
        k: float(np.mean([[row[column] for row in r.metrics[-20:]] for r in v]))
        for k, v in groups.items()
    }


def report_lambda_c(results: list[RunResult], out: Path) -> str:
    groups = swept(results, "lambda_c", "5.0", "lambda_c = ")
    write_rows(out / "curves.csv", curve_rows(groups, ["return", "violation_rate"]))
    plot_panels(
        groups,
        [
            return_panel("Fig. RewardCurve_lambda"),
            ("violation_rate", "training violation rate", "Fig. ViolationCurve_lambda", None),
        ],
        out / "lambda-c.png",
    )
    rows = [(k, score(v)) for k, v in groups.items()]
    finals = _final_returns(groups)
    viol = _final_returns(groups, "violation_rate")
    return "\n\n".join(
        [
            score_table(rows),
            "Last 20 training episodes (mean over seeds), return / violation rate: "
            + ", ".join(f"{k}: {_fmt(finals[k])} / {viol[k]:.1%}" for k in groups)
            + ".",
            "Each configuration's return is on its own lambda_c scale; the held-out trace(PCRB) "
            "and violation rate compare across them. " + LEVEL_NOTE,
        ]
    )


PAPER_MAIN = {"c-happo": "0.35", "happo": "0.53", "ga": "1.34", "random": "13.5"}


def _references(results: list[RunResult], name: str = "heldout") -> dict[str, dict]:
    return {r.spec.method: score([r], name) for r in results if not r.spec.trains}


def report_main(results: list[RunResult], out: Path) -> str:
    groups = group([r for r in results if r.spec.trains], by_method)
    refs = _references(results)
    write_rows(out / "curves.csv", curve_rows(groups, ["return", "pcrb_trace"]))
    plot_panels(
        groups,
        [return_panel("Fig. RewardCurve", refs), pcrb_panel("Fig. PCRBCurve", refs)],
        out / "main.png",
    )
    rows = [(k, score(v)) for k, v in groups.items()] + list(refs.items())
    write_scores(out / "scores.csv", rows)
    conv = []
    for k, v in groups.items():
        _, smoothed = curves(v, "return")
        per_seed = [convergence_episode(c) for c in smoothed]
        conv.append(
            f"{k}: {_episode(convergence_episode(curve_band(smoothed)[0]))} (mean curve; per "
            f"seed {', '.join(_episode(e) for e in per_seed)})"
        )
    return "\n\n".join(
        [
            score_table(rows, PAPER_MAIN),
            "The paper's ordering, judged over the seeds " + ORDERING_RULE,
            ordering_table(seed_traces(rows), [("c-happo", "happo")]),
            "Convergence episode (first episode from which the smoothed training return stays "
            f"within {CONVERGED:.0%} of its final level, the mean of the last 20 episodes; none: "
            "it does not settle before them; the paper: c-happo about 50, happo about 90): "
            + "; ".join(conv)
            + ".",
            "GA, RANDOM and the model-based references need no training: they are drawn as "
            "horizontal lines at their held-out values. " + LEVEL_NOTE,
        ]
    )


def _first_episode(r: RunResult, name: str = "heldout") -> dict[str, np.ndarray]:
    return {k: np.asarray(v) for k, v in r.evals[name]["first_episode"].items()}


def report_tracking(results: list[RunResult], out: Path) -> str:
    shown = [r for r in results if not r.spec.trains or r.spec.seed == 0]
    truth = _first_episode(shown[0])["truth"]
    rows, lines = [], []
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for i in range(3):
        axes[i].plot(truth[:, i], "k-", lw=2.2, label="ground truth")
    for r in shown:
        ep = _first_episode(r)
        err = np.linalg.norm(ep["estimate"][1:, :3] - ep["truth"][1:, :3], axis=1)
        lines.append(
            f"| {r.spec.method} | {_fmt(err.mean())} | {_fmt(err.max())} | "
            f"{_fmt(ep['pcrb_trace'].mean())} |"
        )
        for i in range(3):
            axes[i].plot(ep["estimate"][:, i], lw=1.2, ls="--", label=f"{r.spec.method} (EKF)")
        for t in range(ep["truth"].shape[0]):
            rows.append(
                {
                    "method": r.spec.method,
                    "slot": t,
                    **{f"true_{a}_m": ep["truth"][t, j] for j, a in enumerate("xyz")},
                    **{f"est_{a}_m": ep["estimate"][t, j] for j, a in enumerate("xyz")},
                }
            )
    for i, axis in enumerate("xyz"):
        axes[i].set_xlabel("slot t")
        axes[i].set_ylabel(f"target {axis} [m]")
        axes[i].grid(True, alpha=0.3)
        axes[i].legend(fontsize=8)
    axes[1].set_title("Fig. 2DTargetFlightCurve: first held-out episode (seed 10000)")
    save(fig, out / "tracking.png")
    write_rows(out / "tracking.csv", rows)
    groups = group([r for r in results if r.spec.trains], by_method)
    return "\n\n".join(
        [
            "First held-out episode (seed 10000), training seed 0:\n\n"
            "| method | mean position error [m] | max position error [m] | mean trace(PCRB) |\n"
            "|---|---|---|---|\n" + "\n".join(lines),
            "Over all seeds and the 20 held-out episodes:\n\n"
            + score_table([(k, score(v)) for k, v in groups.items()]),
        ]
    )


def report_trajectories(results: list[RunResult], out: Path) -> str:
    shown = [r for r in results if not r.spec.trains or r.spec.seed == 0]
    fig = plt.figure(figsize=(6.5 * len(shown), 6))
    rows, lines = [], []
    for i, r in enumerate(shown):
        ep = _first_episode(r)
        ax = fig.add_subplot(1, len(shown), i + 1, projection="3d")
        for n in range(ep["uav_positions"].shape[1]):
            p = ep["uav_positions"][:, n]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.5, label=f"UAV {n + 1}")
            ax.scatter(*p[0], s=20)
            lines.append(
                f"| {r.spec.method} | UAV {n + 1} | "
                f"{_fmt(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())} | "
                f"{_fmt(np.linalg.norm(p[-1] - p[0]))} |"
            )
        tr = ep["truth"]
        ax.plot(tr[:, 0], tr[:, 1], tr[:, 2], "k-", lw=2, label="target")
        ax.set_xlabel("x east [m]")
        ax.set_ylabel("y north [m]")
        ax.set_zlabel("z up [m]")
        ax.set_title(f"{r.spec.method}: first held-out episode")
        ax.legend(fontsize=8)
        for t in range(tr.shape[0]):
            rows.append(
                {
                    "method": r.spec.method,
                    "slot": t,
                    **{f"target_{a}_m": tr[t, j] for j, a in enumerate("xyz")},
                    **{
                        f"uav{n + 1}_{a}_m": ep["uav_positions"][t, n, j]
                        for n in range(ep["uav_positions"].shape[1])
                        for j, a in enumerate("xyz")
                    },
                }
            )
    save(fig, out / "trajectories.png")
    write_rows(out / "trajectories.csv", rows)
    return (
        "First held-out episode (seed 10000), training seed 0 (Fig. 3DFlightCurve):\n\n"
        "| method | UAV | path length [m] | start-to-end distance [m] |\n|---|---|---|---|\n"
        + "\n".join(lines)
    )


PAPER_ABLATION = {"c-happo": "< 0.35 (best)", "happo": "0.53 (worst)"}


def report_ablation(results: list[RunResult], out: Path) -> str:
    groups = group([r for r in results if r.spec.trains], by_method)
    refs = _references(results)
    write_rows(out / "curves.csv", curve_rows(groups, ["return", "pcrb_trace"]))
    plot_panels(
        groups,
        [
            return_panel("Fig. AblationRewardCurve"),
            pcrb_panel("Fig. AblationPCRBCurve", refs),
        ],
        out / "ablation.png",
    )
    rows = [(k, score(v)) for k, v in groups.items()]
    order = sorted(rows, key=lambda kv: kv[1]["mean_pcrb_trace"])
    by_median = [k for k, _ in sorted(rows, key=lambda kv: kv[1]["median_of_seeds"])]
    finals = _final_returns(groups)
    paper_claims = [("c-happo", m) for m in ("ncl", "nkr", "nqr", "happo")]
    paper_claims += [(m, "happo") for m in ("ncl", "nkr", "nqr")]
    neighbours = zip(by_median, by_median[1:], strict=False)
    observed = [pair for pair in neighbours if pair not in paper_claims]
    return "\n\n".join(
        [
            score_table(rows + list(refs.items()), PAPER_ABLATION),
            "Ordering by held-out trace(PCRB), best first: "
            + " < ".join(k for k, _ in order)
            + "; by the median of the seeds: "
            + " < ".join(by_median)
            + ". The paper: c-happo best, ncl / nkr / nqr between, happo worst.",
            "The paper's orderings and the neighbours of the observed median order, judged "
            "over the seeds " + ORDERING_RULE,
            ordering_table(seed_traces(rows), paper_claims + observed),
            "Training return over episodes 221-240 (mean over seeds): "
            + ", ".join(f"{k}: {_fmt(v)}" for k, v in finals.items())
            + ". "
            + LEVEL_NOTE,
        ]
    )


def report_uav_count(results: list[RunResult], out: Path) -> str:
    def method(r: RunResult) -> str:  # c-happo trained without fusion is its own strategy
        fused = setting("fusion_weights")(r) == "default"
        return r.spec.method if fused else f"{r.spec.method} trained without fusion"

    groups = group(results, lambda r: f"{method(r)}|{setting('n_uavs')(r)}")
    rows, table = [], []
    for label, runs in groups.items():
        name_of, n = label.split("|")
        for name, shown in (("heldout", "fusion"), ("bs-only", "no UAV fusion")):
            if name not in runs[0].evals:
                continue
            s = score(runs, name)
            rows.append(
                {
                    "method": name_of,
                    "n_uavs": int(n),
                    "sensing": shown,
                    **{k: v for k, v in s.items() if k != "per_seed"},
                }
            )
            table.append((f"{name_of}, N = {n}, {shown}", s))
    write_rows(out / "uav-count.csv", rows)
    methods = list(dict.fromkeys(r["method"] for r in rows))
    untrained = {r.spec.method for r in results if not r.spec.trains}
    fig, axes = plt.subplots(1, 2, figsize=(13, 4.5))
    panels = (
        (axes[0], methods, "log", "Fig. SensingFuseCurve: every method"),
        (axes[1], [m for m in methods if m in untrained], "linear", "model-based only"),
    )
    for ax, shown_methods, scale, title in panels:
        for method in shown_methods:
            color = f"C{methods.index(method)}"
            for shown, style in (("fusion", "-o"), ("no UAV fusion", "--s")):
                sel = [r for r in rows if r["method"] == method and r["sensing"] == shown]
                if not sel:
                    continue
                y = np.array([r["mean_pcrb_trace"] for r in sel])
                err = np.array([y - [r["ci_low"] for r in sel], [r["ci_high"] for r in sel] - y])
                ax.errorbar(
                    [r["n_uavs"] for r in sel],
                    y,
                    yerr=np.maximum(err, 0),
                    fmt=style,
                    color=color,
                    capsize=3,
                    label=f"{method}, {shown}",
                )
        ax.set_yscale(scale)
        ax.set_xlabel("number of UAVs N")
        ax.set_ylabel("held-out mean trace(PCRB)")
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    save(fig, out / "uav-count.png")
    return "\n\n".join(
        [
            score_table(table),
            "'no UAV fusion' scores with the BS's CRB alone (CI weight 1 on the BS, 0 on each "
            "UAV). c-happo flies the same policy (trained with fusion), so the difference is "
            "what the UAVs' echoes add along the same trajectories and beams; 'c-happo trained "
            "without fusion' is trained and scored without them. The model-based "
            "policies plan for the configuration they are scored in (without fusion approach-zf "
            "has no reason to approach and flies as hover-zf). The paper: 2.5 with against 9.0 "
            "without at N = 8.",
        ]
    )


def report_alternatives(results: list[RunResult], out: Path) -> str:
    groups = group(results, lambda r: " ".join([r.spec.method, *r.spec.sets, *r.spec.hp]))
    trained = {k: v for k, v in groups.items() if v[0].spec.trains}
    write_rows(out / "curves.csv", curve_rows(trained, ["return", "pcrb_trace"]))
    plot_panels(
        trained,
        [return_panel("alternatives: training return"), pcrb_panel("alternatives: trace(PCRB)")],
        out / "alternatives.png",
    )
    rows = [(k, score(v)) for k, v in groups.items()]
    write_scores(out / "scores.csv", rows)
    return score_table(rows) + "\n\n" + LEVEL_NOTE


def report_smoke(results: list[RunResult], out: Path) -> str:
    """The check's scores, so that two backends' summaries can be compared."""
    rows = [(k, score(v)) for k, v in group(results, by_method).items()]
    write_scores(out / "scores.csv", rows)
    return score_table(rows)


REPORTS: dict[str, Callable[[list[RunResult], Path], str]] = {
    "rank": report_rank,
    "lambda-c": report_lambda_c,
    "main": report_main,
    "tracking": report_tracking,
    "trajectories": report_trajectories,
    "ablation": report_ablation,
    "uav-count": report_uav_count,
    "alternatives": report_alternatives,
    "smoke": report_smoke,
}
