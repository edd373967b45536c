"""`smo-codegen simulate`: an estimator on a scenario, a recording or a duty cycle, through the
Python reference or compiled generated targets, with a metrics table, the force figures
against the true load (and against [accuracy]) and the paper's plots."""

from __future__ import annotations

import argparse
import csv
import io
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from codegen.cli.common import dump_json
from codegen.cli.generate import st_bench
from codegen.config import AccuracyConfig, Config, load_config
from codegen.config.variants import paper_semantics
from codegen.design.l_search import reference_derivative
from codegen.design.score import force_score, unmet, verdict
from codegen.errors import UserError
from codegen.model.counts import output_scale
from codegen.model.estimators import build_models
from codegen.output import check_not_inputs, check_writable, write_files
from codegen.pipeline import TARGETS, generate
from codegen.records.counts import in_step_units
from codegen.records.recording import csv_text, declared_ranges, load_csv
from codegen.records.scenario import Scenario
from codegen.reference import run_reference
from codegen.targets.st.printer import ST_TYPES
from codegen.verify.metrics import error_metrics
from codegen.verify.recordings import built_in, duty_cycle
from firmware_sim.runners.harness import build
from firmware_sim.world.scenarios import PAPER_SCENARIOS

SUMMARY = "run an estimator on a scenario or recording: metrics and plots"
DESCRIPTION = ("Run an estimator, the float64 Python reference or generated C targets "
               "compiled here, on a paper scenario, a CSV recording or the machine's response "
               "to a duty cycle. Writes metrics.csv (RMS, bias, max and 99th percentile of the "
               "force and velocity errors, against the truth where the recording has it) and "
               "velocity.png, force.png and force_error.png with every target overlaid; with "
               "the truth, prints each target's force figures and whether they meet "
               "[accuracy] (a report: the exit status stays 0).")
RUNNERS = ("reference", *TARGETS)


def add_arguments(p: argparse.ArgumentParser) -> None:
    source = p.add_mutually_exclusive_group()
    source.add_argument("--scenario", choices=list(PAPER_SCENARIOS), default="trapezoid",
                        help="a simulated paper experiment (default: trapezoid)")
    source.add_argument("--recording", metavar="CSV",
                        help="a recording: columns t, x, p_r, p_l and, when known, F, v, a, f")
    source.add_argument("--duty-cycle", metavar="FILE",
                        help="the machine's response to this duty cycle (CSV t, x, F or TOML "
                        "segments), simulated with the configuration's plant, friction and "
                        "sensors, with the exact truth")
    p.add_argument("--duration", type=float, default=20.0, metavar="S",
                   help="length of a simulated scenario in seconds (default: 20)")
    p.add_argument("--config", metavar="FILE",
                   help="TOML configuration (default: the built-in paper parameters)")
    p.add_argument("--estimator", choices=("sta", "hosm"), default="sta",
                   help="which estimator (default: sta)")
    p.add_argument("--target", nargs="+", choices=RUNNERS, default=["reference"],
                   metavar="TARGET", help="what runs the estimator: reference (Python float64) "
                   "or a generated target float64, float32, q31 (C, compiled here), st-lreal, "
                   "st-real (Structured Text, run by firmware_sim/runners/st_executor.py); several "
                   "are overlaid "
                   "(default: reference)")
    p.add_argument("--out", metavar="DIR", default="simulation",
                   help="where metrics.csv and the plots go (default: ./simulation)")
    p.add_argument("--save-recording", metavar="CSV",
                   help="also write the simulated scenario as a recording (columns t, x, p_r, "
                   "p_l and the truth F, v, a, f), the format --recording and tune read")
    p.add_argument("--paper", action="store_true",
                   help="also run the paper's semantics (friction.standstill = \"paper\", "
                   "hosm.filter = \"estimate\") on every target and overlay them, labelled "
                   "TARGET (paper), against the variants the configuration switches on")
    p.add_argument("--json", action="store_true", help="print the metrics as JSON")


def _data(args: argparse.Namespace, config: Config) -> Scenario:
    if args.recording:
        if args.save_recording:
            raise UserError("--save-recording writes a simulated scenario; with --recording "
                            "the recording is already a file")
        return load_csv(args.recording, fs=config.fs, ranges=declared_ranges(config))
    if args.duty_cycle:
        return duty_cycle(config, args.duty_cycle)
    if not 0.01 <= args.duration <= 3600.0:
        raise UserError(f"--duration {args.duration:g}: allowed: 0.01 to 3600 s")
    _check_memory(args.duration, config.fs, len(args.target) * (2 if args.paper else 1))
    return built_in(config, args.scenario, args.duration)


#: What a run holds per sample at its peak, rounded up from the maximum resident size: the
#: scenario and its truth, the plots' paths, and each runner's outputs (a runner being one
#: target, or one target's paper semantics with --paper).
BYTES_PER_SAMPLE = 1000
BYTES_PER_RUNNER = 100


def _check_memory(duration: float, fs: float, runners: int) -> None:
    """Refuse, before any work, a scenario whose run would not fit in the memory available
    (every array holds the whole run), with the longest duration that would."""
    available = available_memory()
    samples = duration * fs
    per_sample = BYTES_PER_SAMPLE + BYTES_PER_RUNNER * runners
    if available is None or samples * per_sample <= available:
        return
    longest = available / per_sample / fs
    raise UserError(f"--duration {duration:g} at sampling.fs = {fs:g} Hz: {samples:.3g} "
                    f"samples need about {samples * per_sample / 2**30:.3g} GiB of memory "
                    f"for {runners} run(s) and {available / 2**30:.3g} GiB are available; "
                    f"allowed here: up to {longest:.3g} s at this rate")


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux's MemAvailable, else the free
    physical pages), or None when the system does not say."""
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None


def estimate(config: Config, estimator: str, runner: str, data: Scenario,
             workdir: Path) -> dict[str, np.ndarray]:
    """The four outputs and status of one runner on the data, as float64 arrays [T]."""
    return in_si(config, _estimate(config, estimator, runner, in_step_units(config, data),
                                   workdir))


def in_si(config: Config, outputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Outputs in SI: in counts mode the velocity and acceleration come in counts of the
    stroke sensor (`codegen.model.counts.output_scale`)."""
    return {k: v * output_scale(config, k) if k != "status" else v for k, v in outputs.items()}


def _estimate(config: Config, estimator: str, runner: str, data: Scenario,
              workdir: Path) -> dict[str, np.ndarray]:
    """`estimate` on data in the step's units."""
    model = build_models(config, estimator)[0]
    if runner == "reference":
        result = run_reference(model, data.inputs())
        return {**{k: v[:, 0] for k, v in result.outputs.items()}, "status": result.status[:, 0]}
    generate(config, workdir, [runner], estimator, st_bench=st_bench(config, [runner]))
    if runner in ST_TYPES:  # the Structured Text, run by the executor of its subset
        from firmware_sim.runners.st_executor import load_block  # blark's parser, only for ST

        return load_block(str(workdir / runner / f"{model.name}.st"),
                          ST_TYPES[runner].name).run(data.inputs())
    lib = build(workdir / runner, model.name)
    if runner == "q31":
        words = lib.run(lib.quantize(data.inputs()))
        return {**lib.to_float(words), "status": words["status"]}
    return lib.run(data.inputs())


def metrics(data: Scenario, outputs: dict[str, np.ndarray], accuracy: AccuracyConfig
            ) -> dict[str, Any]:
    """Force and velocity errors against the truth (velocity: against filtered differences
    of x when there is no truth; force: none without a measured load); with the truth also
    the force figures (codegen/design/score.py) and, when [accuracy] requires anything, the
    requirements they miss."""
    if data.truth is not None:
        velocity_reference = data.truth["v"]
    else:
        velocity_reference, _ = reference_derivative(data, 1)
    result: dict[str, Any] = {
        "force_error": (error_metrics(outputs["force"], data.truth["F"])
                        if data.truth is not None else None),
        "velocity_error": error_metrics(outputs["velocity"], velocity_reference),
        "samples_with_status": int(np.count_nonzero(outputs["status"])),
    }
    if data.truth is not None:
        peak = float(np.max(np.abs(data.truth["F"])))
        result["peak_load"] = peak
        result["force_rms_percent_of_peak"] = (  # free motion has no load to compare with
            100.0 * result["force_error"]["rms"] / peak if peak > 0.0 else None)
        score = force_score(outputs["force"], data)
        result["force_score"] = score.as_dict()
        result["force_score_text"] = score.text()
        if accuracy.required:
            misses = unmet(accuracy, score)
            result["accuracy"] = {"met": not misses, "misses": misses,
                                  "verdict": verdict(accuracy, misses)}
    return result


def _metrics_csv(table: dict[str, dict[str, Any]]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["target", "quantity", "rms", "bias", "max", "p99"])
    for runner, figures in table.items():
        for quantity in ("force_error", "velocity_error"):
            if figures[quantity] is not None:
                m = figures[quantity]
                writer.writerow([runner, quantity, *(f"{m[k]:.6g}" for k in
                                                     ("rms", "bias", "max", "p99"))])
    return out.getvalue()


def _text(table: dict[str, dict[str, Any]], name: str, estimator: str) -> str:
    """The metrics table, then per target its force figures and [accuracy]'s verdict."""
    lines = [f"{estimator.upper()} on {name}",
             "| target | quantity | RMS | bias | max | p99 |", "|---|---|---|---|---|---|"]
    for runner, figures in table.items():
        for quantity, unit in (("force_error", "N"), ("velocity_error", "m/s")):
            m = figures[quantity]
            if m is not None:
                lines.append(f"| {runner} | {quantity} | {m['rms']:.4g} {unit} | "
                             f"{m['bias']:+.3g} {unit} | {m['max']:.4g} {unit} | "
                             f"{m['p99']:.4g} {unit} |")
    for runner, figures in table.items():
        if "force_score_text" in figures:
            lines.append(f"{runner}: force error after the start-up: "
                         f"{figures['force_score_text']}")
    for runner, figures in table.items():
        if "accuracy" in figures:
            lines.append(f"{runner}: {figures['accuracy']['verdict']}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from codegen.cli.plots import traces_png

    config = load_config(args.config)
    out = Path(args.out)
    names = ["metrics.csv", "velocity.png", "force.png", "force_error.png"]
    outputs = [*(out / n for n in names),
               *([Path(args.save_recording)] if args.save_recording else [])]
    check_not_inputs([args.config, args.recording], outputs)
    check_writable(outputs)
    data = _data(args, config)
    runners = list(dict.fromkeys(args.target))
    paper = paper_semantics(config) if args.paper else None
    if paper is not None and paper.digest() == config.digest():
        raise UserError("--paper overlays the paper's semantics on the variants, but the "
                        "configuration switches none on; allowed with friction.standstill = "
                        "\"hold\" or hosm.filter = \"inertia\"")
    with tempfile.TemporaryDirectory() as work:
        outputs = {r: estimate(config, args.estimator, r, data, Path(work)) for r in runners}
        if paper is not None:
            outputs |= {f"{r} (paper)": estimate(paper, args.estimator, r, data,
                                                 Path(work) / "paper") for r in runners}
    table = {r: metrics(data, o, config.accuracy) for r, o in outputs.items()}
    truth = data.truth
    velocity_reference = (truth["v"] if truth is not None else reference_derivative(data, 1)[0])
    simulated = not args.recording  # a scenario's or a duty cycle's simulated truth
    label = ("true v (simulated)" if simulated else "v column of the recording"
             ) if truth is not None else "filtered differences of x"
    load_label = "true load (simulated)" if simulated else "F column of the recording"
    title = args.estimator.upper()
    files: dict[Path, str | bytes] = {
        out / "metrics.csv": _metrics_csv(table),
        out / "velocity.png": traces_png(data.t, velocity_reference, label,
                                         {r: o["velocity"] for r, o in outputs.items()},
                                         "velocity, m/s", f"{title}: velocity estimate"),
        out / "force.png": traces_png(data.t, truth["F"] if truth is not None else None,
                                      load_label, {r: o["force"] for r, o in outputs.items()},
                                      "force, N", f"{title}: load force estimate"),
    }
    if truth is not None:
        files[out / "force_error.png"] = traces_png(
            data.t, None, "", {r: o["force"] - truth["F"] for r, o in outputs.items()},
            "force error, N", f"{title}: estimate - {load_label}")
    if args.save_recording:
        files[Path(args.save_recording)] = csv_text(data)
    write_files(files)
    report = {"source": data.name, "estimator": args.estimator, "metrics": table}
    print(dump_json(report) if args.json else _text(table, data.name, args.estimator))
    return 0
