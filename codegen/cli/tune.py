"""`smo-codegen tune`: the design for the declared machine.

With data that has the true load (a duty cycle run on the configured machine, or a recording
with truth), every design choice is searched and scored against it (codegen/design/search.py)
and the best complete design is written. Without the load, a recording gives the L search of
the paper (eqs. 11, 28); without data, L follows from the declared envelope
(codegen/design/envelope.py). Always printed: the paper's procedure, STA gains (eq. 10),
actuator time constant and chattering frequency (18-22), HOSM gains for any N and a
Butterworth low-pass placed relative to w_c."""

from __future__ import annotations

import argparse
import csv
import io
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w
from scipy.signal import lfilter

from codegen.cli.common import dump_json, progress_bar
from codegen.config import Config, config_from_dict, load_config, read_toml
from codegen.config.actuator import chattering
from codegen.config.gains import binomial_gains, levant_gains, sta_gains
from codegen.design.envelope import envelope_L, envelope_warnings
from codegen.design.l_search import EXPECTED_SEARCH_STEPS, LSearch, search_L
from codegen.design.placement import placement_report
from codegen.design.score import unmet
from codegen.design.search import MIN_SECONDS, Keys, Outcome, applied, expected_candidates
from codegen.design.search import search as design_search
from codegen.errors import UserError
from codegen.model.butterworth import butterworth, gain_at
from codegen.model.lowpass_filter import discretise
from codegen.output import check_not_inputs, check_writable, write_files
from codegen.records.recording import declared_ranges, load_csv
from codegen.records.scenario import Scenario

SUMMARY = "design the estimators for the declared machine: on a duty cycle, every choice"
DESCRIPTION = ("Design the estimators for the declared machine. With --duty-cycle (run on the "
               "configured plant, friction and sensors) or a recording with the true load, "
               "search every design choice (L of each estimator, the low-pass, "
               "friction.standstill and its travel, hosm.filter and its pressure low-pass), "
               "score each against the truth and write the best complete design, never one "
               "that scores worse than the configuration read. With a recording without the "
               "load: the L that minimises the derivative error (eqs. 11 and 28). Without "
               "data: L from the declared envelope. Also printed: the paper's procedure, STA "
               "gains (eq. 10), actuator time constant and chattering frequency (eqs. 18-22), "
               "HOSM gains and a Butterworth low-pass beside eq. (23).")
ESTIMATOR_CHOICES = ("sta", "hosm", "both")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE",
                   help="TOML configuration (default: the built-in paper parameters)")
    data = p.add_mutually_exclusive_group()
    data.add_argument("--duty-cycle", metavar="FILE",
                      help="design on this duty cycle (CSV t, x, F or TOML segments: "
                      "docs/duty_cycle.md), run on the configured machine with exact truth")
    data.add_argument("--recording", metavar="CSV",
                      help="design on this recording (columns t, x, p_r, p_l; with the truth "
                      "F, v, a, f every choice is searched, without it only L)")
    p.add_argument("--estimator", choices=ESTIMATOR_CHOICES, default="both",
                   help="whose L to search (default: both)")
    p.add_argument("--plot", metavar="PNG",
                   help="with --recording: the cost curve over L (one file per estimator: "
                   "NAME_sta.png, NAME_hosm.png when both)")
    p.add_argument("--curve", metavar="CSV",
                   help="with --recording: the cost curve as data (L, cost; per estimator)")
    p.add_argument("--write", metavar="TOML",
                   help="write the design: the --config file itself is updated (comments "
                   "are not kept); a new file gets the whole configuration read with the "
                   "tuned keys; an existing other file is refused")
    p.add_argument("--json", action="store_true", help="print the results as JSON")


def design(config: Config, searched: dict[str, LSearch], sta_L: float, hosm_L: float
           ) -> dict[str, Any]:
    """The paper's procedure at the given L values, as numbers (the JSON of `tune --json`)."""
    k1, k2 = sta_gains(sta_L)
    chat = chattering(config.actuator)
    order = config.hosm.order
    try:
        levant = list(levant_gains(order))
    except UserError:
        levant = None
    cutoff = config.tune.cutoff_ratio * chat.omega_c
    filt = butterworth(config.tune.filter_order, cutoff, config.Ts, config.filter.discretisation)
    results: dict[str, Any] = {
        "sta": {"L": sta_L, "k1": k1, "k2": k2},
        "actuator": {"mu_v": chat.mu_v, "mu_h": chat.mu_h, "mu": chat.mu,
                     "dominant": chat.dominant, "omega_h": config.actuator.omega_h,
                     "zeta_h": config.actuator.zeta_h},
        "chattering": {"K_omega": config.actuator.K_omega, "omega_c": chat.omega_c},
        "hosm": {"order": order, "L": hosm_L, "binomial": list(binomial_gains(order)),
                 "binomial_unrounded": list(binomial_gains(order, rounded=False)),
                 "levant": levant, "written": config.tune.hosm_gains},
        "filter": {"design": "butterworth", "order": filt.order, "cutoff": cutoff,
                   "cutoff_ratio": config.tune.cutoff_ratio,
                   "numerator": list(filt.numerator), "denominator": list(filt.denominator),
                   "discretisation": filt.method, "fs": config.fs, "b": list(filt.b),
                   "a": list(filt.a),
                   "gain_at_omega_c": gain_at(filt.numerator, filt.denominator, chat.omega_c),
                   "configured": {
                       "numerator": list(config.filter.numerator),
                       "denominator": list(config.filter.denominator),
                       "gain_at_omega_c": gain_at(config.filter.numerator,
                                                  config.filter.denominator, chat.omega_c)}},
    }
    for estimator, found in searched.items():
        results[f"L_search_{estimator}"] = {
            "L": found.L, "cost": found.best_cost, "reference": found.reference,
            "evaluations": found.evaluations, "grid": list(found.grid),
            "cost_curve": list(found.cost)}
    return results


def _numbers(values: list[float]) -> str:
    return ", ".join(f"{v:.4g}" for v in values)


def text_report(r: dict[str, Any]) -> str:
    sta, act, chat, hosm, filt = r["sta"], r["actuator"], r["chattering"], r["hosm"], r["filter"]
    lines = [
        f"STA (eq. 10), L = {sta['L']:.4g} m/s^2: k2 = 1.1 L = {sta['k2']:.4g}, "
        f"k1 = 2.028 sqrt(k2) = {sta['k1']:.4g}",
        f"actuator (eqs. 19-22): mu_v = {act['mu_v'] * 1e3:.4g} ms, mu_h = "
        f"{act['mu_h'] * 1e3:.4g} ms (w0,h = {act['omega_h']:.4g} rad/s, zeta_h = "
        f"{act['zeta_h']:.3g}); mu = {act['mu'] * 1e3:.4g} ms, set by the {act['dominant']}",
        f"chattering (eq. 18): w_c = K_omega / mu = {chat['K_omega']:g} / mu = "
        f"{chat['omega_c']:.4g} rad/s",
        f"HOSM N = {hosm['order']}, L = {hosm['L']:.4g}: binomial C(N,i) 1.1^(i/N) = "
        f"{_numbers(hosm['binomial'])} (unrounded {_numbers(hosm['binomial_unrounded'])}); "
        "Levant's table " + (_numbers(hosm["levant"]) if hosm["levant"] else "stops at N = 6"),
        f"low-pass: Butterworth of order {filt['order']} at {filt['cutoff_ratio']:g} w_c = "
        f"{filt['cutoff']:.4g} rad/s: G(s) = [{_numbers(filt['numerator'])}] / "
        f"[{_numbers(filt['denominator'])}]; eq. (23) as configured: "
        f"[{_numbers(filt['configured']['numerator'])}] / "
        f"[{_numbers(filt['configured']['denominator'])}]",
        f"  {filt['discretisation']} at {filt['fs']:g} Hz: b = [{_numbers(filt['b'])}], "
        f"a = [{_numbers(filt['a'])}]",
        f"  |G(j w_c)|: designed {filt['gain_at_omega_c']:.3f}, configured "
        f"{filt['configured']['gain_at_omega_c']:.3f}",
    ]
    for estimator in ("sta", "hosm"):
        found = r.get(f"L_search_{estimator}")
        if found:
            lines.append(f"L search ({estimator}): L = {found['L']:.4g}, mean squared error "
                         f"{found['cost']:.4g} after {found['evaluations']} runs; reference: "
                         f"{found['reference']}")
    lines += _placement_lines(r.get("hosm_filter_placement"))
    return "\n".join(lines)


def _placement_lines(placement: dict[str, Any] | None) -> list[str]:
    """HOSM's filter placement (codegen/design/placement.py), when a recording was given."""
    if placement is None:
        return []
    guess = placement["prediction"]
    predicted = ", ".join(f"{k} {v:.3g} N" for k, v in guess["predicted_rms_N"].items())
    noise = guess["pressure_noise_N"]
    lines = [f"HOSM filter placement (hosm.filter): pressure noise on u {noise:.3g} N RMS; "
             f"predicted error through u: {predicted}",
             f"  expected best: {guess['expected_best']}, because {guess['why']}"]
    if "measured" in placement:
        found = placement["measured"]
        errors = ", ".join(f"{k} {v:.4g} N" for k, v in found["rms_N"].items())
        lines.append(f"  measured against the recording's F: {errors}; best: {found['best']}")
    return lines


def _output_path(path: str, estimator: str, several: bool) -> Path:
    target = Path(path)
    return target.with_name(f"{target.stem}_{estimator}{target.suffix}") if several else target


def _curve_csv(found: LSearch) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["L", "mean_squared_error"])
    writer.writerows((f"{L:.17g}", f"{c:.17g}") for L, c in zip(found.grid, found.cost,
                                                               strict=True))
    return out.getvalue()


def _same_file(one: Path, other: Path) -> bool:
    try:
        return one.samefile(other)
    except OSError:
        return False


def check_write_target(path: Path, config_path: str | None) -> None:
    """--write goes into the --config file itself (an update) or a new file; any other
    existing file is refused, so that a design for one machine never lands in another
    machine's configuration, and a file that is not a configuration is never overwritten."""
    check_writable([path])
    if not path.exists() or (config_path and _same_file(path, Path(config_path))):
        return
    try:
        other = read_toml(path.read_text(encoding="utf-8"), f"--write {path}")
        config_from_dict(other, source=str(path))
    except (OSError, UnicodeDecodeError, UserError):
        raise UserError(f"--write {path}: an existing file that is not a configuration; "
                        "allowed: the --config file (updated) or a new file") from None
    raise UserError(f"--write {path}: an existing configuration other than --config "
                    f"{config_path or '(the built-in default)'}; the design is for the "
                    f"configuration read: give --config {path} to tune that one, or name a "
                    "new file")


def written_configuration(path: Path, raw: dict[str, Any], keys: Keys) -> str:
    """The TOML that --write puts into `path`: the configuration read (as its file has it)
    with the tuned keys, checked by the configuration's own rules."""
    try:
        written = applied(raw, keys)
    except UserError as err:
        raise UserError(f"--write {path}: {err}; nothing written") from None
    config_from_dict(written, source=str(path))
    return tomli_w.dumps(written)


def paper_keys(results: dict[str, Any], searched: set[str]) -> Keys:
    """What the paper's procedure tunes: STA k1, k2 (and L when searched or from the
    envelope); HOSM gains as tune.hosm_gains says (and L likewise); the designed low-pass."""
    gains = results["hosm"][results["hosm"]["written"]]
    if gains is None:
        raise UserError(f"--write: Levant's table has no gains for N = "
                        f"{results['hosm']['order']}; set tune.hosm_gains = \"binomial\"")
    keys: Keys = {("sta", "k1"): results["sta"]["k1"], ("sta", "k2"): results["sta"]["k2"],
                  ("hosm", "gains"): gains,
                  ("filter", "numerator"): results["filter"]["numerator"],
                  ("filter", "denominator"): results["filter"]["denominator"]}
    if "sta" in searched:
        keys[("sta", "L")] = results["sta"]["L"]
    if "hosm" in searched:
        keys[("hosm", "L")] = results["hosm"]["L"]
    return keys


#: The L search runs the reference L_grid + 12 times over the recording, on all grid values
#: at once (20 s at 2 kHz take about 15 s for both estimators): at most this long a stretch.
MAX_SEARCH_SECONDS = 60.0


def shortened(recording: Scenario, fs: float) -> Scenario:
    """The first MAX_SEARCH_SECONDS of a longer recording, said on stderr: L is a property
    of the machine's motion, which a minute shows as well as an hour."""
    keep = int(MAX_SEARCH_SECONDS * fs) + 1
    if len(recording.t) <= keep:
        return recording
    print(f"smo-codegen tune: note: the search uses the first {MAX_SEARCH_SECONDS:g} s "
          f"({keep} of {len(recording.t)} samples) of {recording.name}", file=sys.stderr)
    truth = None if recording.truth is None else {k: v[:keep] for k, v in
                                                  recording.truth.items()}
    return Scenario(recording.name, recording.t[:keep], recording.x[:keep],
                    recording.p_r[:keep], recording.p_l[:keep], truth)


def _raw(path: str | None) -> dict[str, Any]:
    """The configuration as its file has it ({} for the built-in default)."""
    if path is None:
        return {}
    return read_toml(Path(path).read_text(encoding="utf-8"), path)


def lowpass_warnings(config: Config, data: Scenario) -> list[str]:
    """A low-pass G whose cut-off lies below the band of the data's true load, with what its
    lag alone costs on it: RMS(F - G F)."""
    if data.truth is None or "F" not in data.truth:
        return []
    load = data.truth["F"]
    spectrum = np.abs(np.fft.rfft(load - np.mean(load))) ** 2
    total = float(np.sum(spectrum))
    if total == 0.0:
        return []
    omega = 2.0 * np.pi * np.fft.rfftfreq(len(load), 1.0 / config.fs)
    band = float(omega[np.searchsorted(np.cumsum(spectrum) / total, LOAD_BAND_SHARE)])
    grid = np.logspace(-3, np.log10(np.pi * config.fs), 2000)
    gains = np.array([gain_at(config.filter.numerator, config.filter.denominator, w)
                      for w in grid])
    cutoff = float(grid[np.argmax(gains < 1.0 / np.sqrt(2.0))]) if np.any(
        gains < 1.0 / np.sqrt(2.0)) else float("inf")
    if cutoff >= band:
        return []
    b, a = discretise(config.filter, config.Ts)
    lag = float(np.sqrt(np.mean((lfilter(b, a, load) - load) ** 2)))
    return [f"the low-pass G's cut-off {cutoff:.4g} rad/s is below the band of the load "
            f"({LOAD_BAND_SHARE:.0%} of its power below {band:.4g} rad/s): G's lag alone costs "
            f"{lag:.4g} N RMS on {data.name}"]


#: The share of the load's power (mean removed) that defines its band.
LOAD_BAND_SHARE = 0.99


def _data(args: argparse.Namespace, config: Config) -> Scenario | None:
    if args.duty_cycle:  # refused, as in simulate and verify, where the response leaves
        from codegen.verify.recordings import duty_cycle  # the declared ranges

        return duty_cycle(config, args.duty_cycle)
    if args.recording:
        data = shortened(load_csv(args.recording, fs=config.fs,
                                  ranges=declared_ranges(config)), config.fs)
        seconds = float(data.t[-1] - data.t[0])
        if seconds < MIN_SECONDS:
            raise UserError(f"--recording {args.recording}: {len(data.t)} samples, {seconds:g} "
                            f"s; tune needs at least {MIN_SECONDS:g} s of data")
        return data
    return None


def _outcome_lines(outcome: Outcome, config: Config) -> list[str]:
    lines = ["design search against the true load (after the first second):"]
    for estimator in ("sta", "hosm"):
        lines.append(f"  {estimator.upper()} before: {outcome.before[estimator].text()}")
        lines.append(f"  {estimator.upper()} after:  {outcome.after[estimator].text()}")
    if outcome.choices:
        lines.append("  chosen: " + ", ".join(f"{k} {v}" for k, v in outcome.choices.items()))
    lines += [f"  note: {n}" for n in outcome.notes]
    if config.accuracy.required:
        for estimator in ("sta", "hosm"):
            misses = unmet(config.accuracy, outcome.after[estimator])
            lines.append(f"  [accuracy] {estimator.upper()}: "
                         + ("; ".join(misses) if misses else "met"))
    return lines


def in_si(config: Config) -> Config:
    """The configuration with SI inputs (the same design, sensors.input = "si")."""
    if not config.sensors.counts:
        return config
    return replace(config, sensors=replace(config.sensors, input="si", x=None, p_r=None,
                                           p_l=None))


def _raw_in_si(raw: dict) -> dict:
    """The parsed TOML with sensors.input = "si", for the candidates the search reads."""
    sensors = raw.get("sensors")
    if not isinstance(sensors, dict) or sensors.get("input") != "counts":
        return raw
    return {**raw, "sensors": {**sensors, "input": "si"}}


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    if (args.plot or args.curve) and not args.recording:
        raise UserError("--plot and --curve show the L search of a recording: give "
                        "--recording CSV")
    estimators = ["sta", "hosm"] if args.estimator == "both" else [args.estimator]
    several = args.estimator == "both"
    shown = [_output_path(p, e, several) for p in (args.plot, args.curve) if p
             for e in estimators]
    check_not_inputs([args.config, args.recording, args.duty_cycle], shown)
    # --write may update --config
    check_not_inputs([args.recording, args.duty_cycle], [*shown, args.write])
    check_writable(shown)
    if args.write:
        check_write_target(Path(args.write), args.config)
    raw = _raw(args.config)
    # The design is in SI whatever the step's inputs (its L and gains are SI quantities, and
    # the recordings are SI): sensor words change only how the generated code takes them.
    config, design_raw = in_si(config), _raw_in_si(raw)
    data = _data(args, config)  # refused before any warning: a refusal is one line
    for line in envelope_warnings(config):
        print(f"smo-codegen tune: warning: {line}", file=sys.stderr)
    for line in lowpass_warnings(config, data) if data is not None else []:
        print(f"smo-codegen tune: warning: {line}", file=sys.stderr)
    searched: dict[str, LSearch] = {}
    outcome: Outcome | None = None
    truth = data is not None and data.truth is not None and "F" in data.truth
    if data is not None and (not truth or args.plot or args.curve):
        values = config.tune.L_grid + EXPECTED_SEARCH_STEPS  # each L the reference runs
        with progress_bar(values * len(estimators), "L search", "L") as bar:
            for estimator in estimators:
                searched[estimator] = search_L(data, estimator, config, bar.update)
    if data is not None and truth:
        with progress_bar(expected_candidates(config, estimators), "design search",
                          "design") as bar:
            outcome = design_search(design_raw, config, data, estimators, bar.update)
        tuned = config_from_dict(applied(design_raw, outcome.keys), config.source)
        for line in envelope_warnings(tuned) if outcome.keys else []:
            print(f"smo-codegen tune: warning: the tuned design: {line} (the data asked no "
                  "more; narrow ranges.a to what the machine does, or keep the larger L)",
                  file=sys.stderr)
        results = design(tuned, searched, tuned.sta.L, tuned.hosm.L)
        results["search"] = {"keys": {f"{s}.{k}": v for (s, k), v in outcome.keys.items()},
                             "choices": outcome.choices, "notes": outcome.notes,
                             "before": {e: v.as_dict() for e, v in outcome.before.items()},
                             "after": {e: v.as_dict() for e, v in outcome.after.items()}}
        keys = outcome.keys
    elif data is not None:
        results = design(config, searched,
                         searched["sta"].L if "sta" in searched else config.sta.L,
                         searched["hosm"].L if "hosm" in searched else config.hosm.L)
        keys = paper_keys(results, set(searched))
    else:
        envelope = {e: envelope_L(config, e) for e in estimators}
        results = design(config, {}, envelope.get("sta", config.sta.L),
                         envelope.get("hosm", config.hosm.L))
        results["envelope_L"] = envelope
        keys = paper_keys(results, set(envelope))
    if data is not None and "hosm" in estimators and outcome is None:
        results["hosm_filter_placement"] = placement_report(config, data)
    files: dict[Path, str | bytes] = {}
    for estimator, found in searched.items():
        if args.plot:
            from codegen.cli.plots import cost_curve_png
            files[_output_path(args.plot, estimator, several)] = cost_curve_png(found)
        if args.curve:
            files[_output_path(args.curve, estimator, several)] = _curve_csv(found)
    if args.write:
        files[Path(args.write)] = written_configuration(Path(args.write), raw, keys)
    if files:
        write_files(files)
    if args.json:
        print(dump_json(results))
    else:
        print(text_report(results))
        if outcome is not None:
            print("\n".join(_outcome_lines(outcome, config)))
    return 0
