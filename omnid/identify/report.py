"""The outputs of ``omnid identify``: ``fitted.toml``, ``report.md`` and the PNG figures."""

from __future__ import annotations

import math
from pathlib import Path

from omnid.config.values import format_value
from omnid.identify.keys import split_key
from omnid.identify.residuals import window_means
from omnid.identify.session import Identification, Run

FITTED = "fitted.toml"
REPORT = "report.md"


def fitted_toml(ident: Identification) -> str:
    """The overlay: only the fitted keys, by section (``omnid run --config fitted.toml``)."""
    r = ident.result
    lines = [
        "# omnid identify: fitted parameters (an overlay of the base configuration)",
        f"# logs: {', '.join(run.path.name for run in ident.runs)}",
        f"# cost {r.cost:.6g} (preset {r.start_cost:.6g})"
        + ("; interrupted: best fit so far" if r.interrupted else ""),
    ]
    sections: dict[str, dict[str, object]] = {}
    for key in r.values:
        name = split_key(key)[0]
        section, _, field_name = name.partition(".")
        sections.setdefault(section, {})[field_name] = getattr(
            getattr(ident.fitted, section), field_name
        )
    for section, items in sections.items():
        lines += ["", f"[{section}]"]
        lines += [f"{name} = {format_value(value)}" for name, value in items.items()]
    return "\n".join(lines) + "\n"


def _fmt(v: float) -> str:
    return "inf" if not math.isfinite(v) else f"{v:.4g}"


def _pose_lines(ident: Identification) -> list[str]:
    """The pose logs: their source, clock and measurement delay (none without poses)."""
    out = []
    for run in ident.runs:
        if run.signals.pose_blocks:
            out.append(
                f"- Poses of {run.path.name}: {run.pose_source}; measurement delay "
                f"{run.signals.pose_delay_s * 1e3:.3g} ms applied (cross-correlation of the pose "
                "accelerations at the preset, on top of the command-to-effect delay)."
            )
    return [*out, ""] if out else []


def report_markdown(ident: Identification, figures: list[str]) -> str:
    """The report: inputs, parameter table, correlations, errors, warnings, figures."""
    r = ident.result
    out = ["# omnid identify report", ""]
    if r.interrupted:
        out += ["**Interrupted (Ctrl+C): the best fit so far, without intervals.**", ""]
    out += [
        "## Logs",
        "",
        "| log | duration (s) | frames decoded | did not decode |",
        "|---|---|---|---|",
    ]
    for run in ident.runs:
        d = run.data
        bad = sum(v for k, v in d.counts.items() if k.startswith("rejected"))
        good = sum(v for k, v in d.counts.items() if not k.startswith("rejected"))
        out.append(f"| {run.path.name} | {d.duration_s:.3g} | {good} | {bad} |")
    out += [
        "",
        f"Command-to-effect delay: {ident.delay_s * 1e3:.3g} ms applied (cross-correlation of "
        "the wheel speeds; under two controller periods it is not applied). The delay is not a "
        "configuration key: the emulator's own delay is its bus.",
        "",
        *_pose_lines(ident),
        "## Parameters",
        "",
        "| key | preset | fitted | 95 % interval | unit | |",
        "|---|---|---|---|---|---|",
    ]
    for i, k in enumerate(ident.problem_keys):
        lo, hi = r.interval(i)
        flag = "unidentifiable" if k.key in r.unidentifiable else ""
        if k.key in r.at_bound:
            flag = (flag + ", at a bound").lstrip(", ")
        out.append(
            f"| `{k.key}` | {_fmt(k.ref)} | {_fmt(r.values[k.key])} | "
            f"{_fmt(lo)} .. {_fmt(hi)} | {k.unit} | {flag} |"
        )
    out += [
        "",
        "Intervals: from the Jacobian (columns low-passed over 100 ms), (J^T J)^-1 times the "
        "residual variance counted per autocorrelation time "
        f"({r.autocorrelation_windows:.1f} windows of 10 ms); they hold when the model's "
        "structure is right.",
        "",
        f"Cost (sum over signals of the mean squared normalised error): preset "
        f"{r.start_cost:.4g}, fitted {r.cost:.4g}; {r.evaluations} batched evaluations, "
        f"{r.rows} candidate replays, {r.seconds:.1f} s in the model, {r.starts} trust-region "
        "starts.",
        "",
    ]
    keys = [k.key for k in ident.problem_keys]
    if len(keys) > 1:
        out += [
            "## Correlation",
            "",
            "| | " + " | ".join(f"{i + 1}" for i in range(len(keys))) + " |",
        ]
        out.append("|---" * (len(keys) + 1) + "|")
        for i, key in enumerate(keys):
            row = " | ".join(f"{r.correlation[i, j]:+.2f}" for j in range(len(keys)))
            out.append(f"| {i + 1} `{key}` | {row} |")
        out.append("")
    if r.unidentifiable:
        out += ["## Unidentifiable", ""]
        out += [f"- `{key}`: {why}" for key, why in r.unidentifiable.items()]
        out.append("")
    out += ["## Errors (RMS of 10 ms means)", ""]
    for run in ident.runs + ((ident.holdout,) if ident.holdout else ()):
        title = f"{run.path.name}" + (" (held out)" if run is ident.holdout else "")
        out += _error_table(ident, run, title)
    if ident.holdout is not None:
        pre = ident.error(ident.holdout, ident.base)
        fit = ident.error(ident.holdout, ident.fitted)
        out += [
            f"Held-out cost: preset {pre:.4g}, fitted {fit:.4g} ({fit / pre:.2f} of the preset's).",
            "",
        ]
    if ident.warnings:
        out += ["## Warnings", ""] + [f"- {w}" for w in ident.warnings] + [""]
    if figures:
        out += ["## Figures", ""] + [f"![{f}]({f})" for f in figures] + [""]
    return "\n".join(out)


def _error_table(ident: Identification, run: Run, title: str) -> list[str]:
    traces = run.trace([ident.base, ident.fitted])
    pre = run.signals.rms_errors(traces, 0)
    fit = run.signals.rms_errors(traces, 1)
    out = [f"### {title}", "", "| signal | unit | preset | fitted |", "|---|---|---|---|"]
    for b in run.signals.blocks:
        out.append(f"| {b.label} | {b.unit} | {pre[b.label]:.4g} | {fit[b.label]:.4g} |")
    return out + [""]


def figures(ident: Identification, out_dir: Path) -> list[str]:
    """Measured vs simulated (preset, fitted) per wheel, and the residuals of the 10 ms
    means: speed and current of each log."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    for run in ident.runs + ((ident.holdout,) if ident.holdout else ()):
        traces = run.trace([ident.base, ident.fitted])
        for signal, unit in (("speed", "rpm"), ("current", "A")):
            blocks = [b for b in run.signals.blocks if b.name == signal]
            if not blocks:
                continue
            fig, axes = plt.subplots(
                len(blocks),
                2,
                figsize=(12, 2.4 * len(blocks)),
                sharex=True,
                squeeze=False,
                gridspec_kw={"width_ratios": (2, 1)},
            )
            for (ax, rax), b in zip(axes, blocks, strict=True):
                model = run.signals.model_values(traces, b)
                ax.plot(b.t_s, b.measured, ".", ms=1.5, color="0.5", label="measured")
                ax.plot(b.t_s, model[0], lw=0.8, label="preset")
                ax.plot(b.t_s, model[1], lw=0.8, label="fitted")
                ax.set_ylabel(f"{b.label} ({unit})")
                t_w = window_means(b.t_s[None, :], b.starts)[0]
                means = window_means(model, b.starts) - b.windowed
                rax.plot(t_w, means[0], lw=0.6, label="preset - measured")
                rax.plot(t_w, means[1], lw=0.6, label="fitted - measured")
                rax.set_ylabel(f"residual ({unit})")
            axes[0, 0].legend(loc="upper right", fontsize=7)
            axes[0, 1].legend(loc="upper right", fontsize=7)
            axes[-1, 0].set_xlabel("t (s)")
            axes[-1, 1].set_xlabel("t (s), 10 ms means")
            fig.tight_layout()
            name = f"{run.path.stem}-{signal}.png"
            fig.savefig(out_dir / name, dpi=90)
            plt.close(fig)
            names.append(name)
    return names


def write_outputs(ident: Identification, out_dir: Path, draw: bool = True) -> list[Path]:
    """Write ``fitted.toml``, the figures (unless not ``draw``) and ``report.md`` into
    ``out_dir``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / FITTED).write_text(fitted_toml(ident), encoding="utf-8")
    names = figures(ident, out_dir) if draw else []
    (out_dir / REPORT).write_text(report_markdown(ident, names), encoding="utf-8")
    return [out_dir / FITTED, out_dir / REPORT, *(out_dir / n for n in names)]
