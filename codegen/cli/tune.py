"""`smo-codegen tune`: the paper's design procedure, from the configuration (and a recording
for L): STA gains (eq. 10), actuator time constant and chattering frequency (18-22), HOSM
gains for any N, a Butterworth low-pass placed relative to w_c, and the L search (11, 28)."""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path
from typing import Any

import tomli_w

from codegen.cli.common import dump_json, progress_bar
from codegen.config import Config, config_from_dict, load_config, read_toml
from codegen.design.actuator import chattering
from codegen.design.gains import binomial_gains, levant_gains, sta_gains
from codegen.design.l_search import EXPECTED_SEARCH_STEPS, LSearch, search_L
from codegen.design.lowpass import butterworth, gain_at
from codegen.design.placement import placement_report
from codegen.errors import UserError
from codegen.output import check_not_inputs, check_writable, write_files
from codegen.records.scenario import Scenario
from firmware_sim.recording import declared_ranges, load_csv

SUMMARY = "derive gains, chattering frequency, low-pass and L by the paper's procedure"
DESCRIPTION = ("Derive the estimators' parameters by the paper's procedure: the STA gains "
               "(eq. 10), the actuator time constant and chattering frequency (eqs. 18-22), "
               "the HOSM gains (binomial and Levant's), a Butterworth low-pass with its "
               "continuous form beside eq. (23), and, given a recording, the L that "
               "minimises the derivative error (eqs. 11 and 28).")
ESTIMATOR_CHOICES = ("sta", "hosm", "both")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE",
                   help="TOML configuration (default: the built-in paper parameters)")
    p.add_argument("--recording", metavar="CSV",
                   help="search L on this recording (columns t, x, p_r, p_l, and v, a when "
                   "the truth is known); without it L is the configured one")
    p.add_argument("--estimator", choices=ESTIMATOR_CHOICES, default="both",
                   help="whose L to search (default: both)")
    p.add_argument("--plot", metavar="PNG",
                   help="with --recording: the cost curve over L (one file per estimator: "
                   "NAME_sta.png, NAME_hosm.png when both)")
    p.add_argument("--curve", metavar="CSV",
                   help="with --recording: the cost curve as data (L, cost; per estimator)")
    p.add_argument("--write", metavar="TOML",
                   help="put the results (STA k1, k2; HOSM gains as tune.hosm_gains says; the "
                   "designed low-pass; L when searched) into this configuration file, "
                   "creating it or updating its keys (comments are not kept)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")


def design(config: Config, searched: dict[str, LSearch]) -> dict[str, Any]:
    """Every tuned value, as numbers (the JSON of `tune --json`)."""
    sta_L = searched["sta"].L if "sta" in searched else config.sta.L
    hosm_L = searched["hosm"].L if "hosm" in searched else config.hosm.L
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


def updated_configuration(path: Path, results: dict[str, Any], searched: set[str]) -> str:
    """The file's TOML with the tuned keys set, checked by the configuration's own rules."""
    raw: dict[str, Any] = {}
    check_writable([path])
    if path.exists():
        try:
            raw = read_toml(path.read_text(encoding="utf-8"), f"--write {path}")
        except (OSError, UnicodeDecodeError) as err:
            reason = err.strerror if isinstance(err, OSError) else "not UTF-8 text"
            raise UserError(f"--write {path}: cannot read the existing file ({reason}); "
                            "nothing written") from None
    for section in ("sta", "hosm", "filter"):
        if not isinstance(raw.setdefault(section, {}), dict):
            raise UserError(f"--write {path}: [{section}] in the existing file is "
                            f"{raw[section]!r}, not a table of keys; nothing written")
    sta, hosm, filt = (raw[s] for s in ("sta", "hosm", "filter"))
    sta.update(k1=results["sta"]["k1"], k2=results["sta"]["k2"])
    gains = results["hosm"][results["hosm"]["written"]]
    if gains is None:
        raise UserError(f"--write: Levant's table has no gains for N = "
                        f"{results['hosm']['order']}; set tune.hosm_gains = \"binomial\"")
    hosm["gains"] = gains
    if "sta" in searched:
        sta["L"] = results["sta"]["L"]
    if "hosm" in searched:
        hosm["L"] = results["hosm"]["L"]
    filt.update(numerator=results["filter"]["numerator"],
                denominator=results["filter"]["denominator"])
    config_from_dict(raw, source=str(path))
    return tomli_w.dumps(raw)


#: The L search runs the reference L_grid + 12 times over the recording, on all grid values
#: at once (20 s at 2 kHz take about 15 s for both estimators): at most this long a stretch.
MAX_SEARCH_SECONDS = 60.0


def shortened(recording: Scenario, fs: float) -> Scenario:
    """The first MAX_SEARCH_SECONDS of a longer recording, said on stderr: L is a property
    of the machine's motion, which a minute shows as well as an hour."""
    keep = int(MAX_SEARCH_SECONDS * fs) + 1
    if len(recording.t) <= keep:
        return recording
    print(f"smo-codegen tune: note: the L search uses the first {MAX_SEARCH_SECONDS:g} s "
          f"({keep} of {len(recording.t)} samples) of {recording.name}", file=sys.stderr)
    truth = None if recording.truth is None else {k: v[:keep] for k, v in
                                                  recording.truth.items()}
    return Scenario(recording.name, recording.t[:keep], recording.x[:keep],
                    recording.p_r[:keep], recording.p_l[:keep], truth)


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    if (args.plot or args.curve) and not args.recording:
        raise UserError("--plot and --curve show the L search: give --recording CSV")
    estimators = ["sta", "hosm"] if args.estimator == "both" else [args.estimator]
    several = args.estimator == "both"
    shown = [_output_path(p, e, several) for p in (args.plot, args.curve) if p
             for e in estimators]
    check_not_inputs([args.config, args.recording], shown)
    check_not_inputs([args.recording], [*shown, args.write])  # --write may update --config
    check_writable([*shown, *([Path(args.write)] if args.write else [])])
    searched: dict[str, LSearch] = {}
    if args.recording:
        recording = shortened(load_csv(args.recording, fs=config.fs,
                                       ranges=declared_ranges(config)), config.fs)
        values = config.tune.L_grid + EXPECTED_SEARCH_STEPS  # each L the reference runs
        with progress_bar(values * len(estimators), "L search") as bar:
            for estimator in estimators:
                searched[estimator] = search_L(recording, estimator, config, bar.update)
    results = design(config, searched)
    if args.recording and "hosm" in estimators:
        results["hosm_filter_placement"] = placement_report(config, recording)
    files: dict[Path, str | bytes] = {}
    for estimator, found in searched.items():
        if args.plot:
            from codegen.cli.plots import cost_curve_png
            files[_output_path(args.plot, estimator, several)] = cost_curve_png(found)
        if args.curve:
            files[_output_path(args.curve, estimator, several)] = _curve_csv(found)
    if args.write:
        files[Path(args.write)] = updated_configuration(Path(args.write), results,
                                                        set(searched))
    if files:
        write_files(files)
    print(dump_json(results) if args.json else text_report(results))
    return 0
