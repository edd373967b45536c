"""Estimator names that would break some target are refused by the configuration, through
the real command line: one line on stderr, exit status 2, nothing written. And the names
codegen/config/names.py derives are every name-based identifier the generated files use."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest

from codegen.cli import generate
from codegen.config.names import c_identifiers, file_names, st_identifiers
from tests.cli.helpers import in_process
from tests.conftest import ESTIMATOR_NAMES, GENERATED

CASES = {
    "leading underscore (C99 7.1.3)": ({"sta": "_sta"}, "C99 7.1.3 reserves"),
    "capital after underscore": ({"hosm": "_Hosm"}, "begin with '_'"),
    "double underscore": ({"sta": "sta__x"}, "'__'"),
    "trailing underscore": ({"hosm": "hosm_"}, "'__'"),
    "C keyword": ({"sta": "double"}, "C (or Python) keyword"),
    "ST keyword, any case": ({"sta": "Function_Block"}, "keyword FUNCTION_BLOCK of IEC 61131-3"),
    "ST keyword of a test bench": ({"hosm": "var"}, "keyword VAR of IEC 61131-3"),
    "C99 future library: str...": ({"sta": "strobe"}, "C99 7.26.10-11"),
    "C99 errno macros: E...": ({"hosm": "engine"}, "C99 7.26.3"),
    "C99 stdint types": ({"sta": "uint_obs"}, "C99 7.26.8"),
    "the block's own variable": ({"sta": "Force"}, "variable of the ST block"),
    "IEC 61131-3 third edition": ({"sta": "ltime"}, "keyword LTIME"),
    "Instruction List operator": ({"hosm": "ld"}, "keyword LD"),
    "CODESYS section": ({"sta": "var_stat"}, "keyword VAR_STAT"),
    "CODESYS operator": ({"hosm": "Adr"}, "keyword ADR"),
    "TwinCAT type": ({"sta": "xint"}, "keyword XINT"),
    "type conversion": ({"sta": "real_to_int"}, "type conversion REAL_TO_INT"),
    "third edition conversion": ({"hosm": "To_Lreal"}, "type conversion TO_LREAL"),
    "an internal variable of the block": ({"sta": "chi_bar"},
                                          "one of its or its test bench's variables"),
    "a variable of the test bench": ({"hosm": "Passed"},
                                     "one of its or its test bench's variables"),
    "a file q31 writes": ({"sta": "smo_fixed"}, "writes smo_fixed.h"),
    "same after upper-casing": ({"sta": "Obs", "hosm": "obs"}, "macros are upper-cased"),
    "a test bench's name": ({"sta": "obs", "hosm": "obs_testbench"}, "case is ignored"),
    "the same name": ({"sta": "obs", "hosm": "obs"}, "are both 'obs'"),
    "not a string": ({"sta": 3}, "not a usable C name"),
}


def _toml(names: dict) -> str:
    return "".join(f"[{section}]\nname = {value!r}\n".replace("'", '"')
                   for section, value in names.items())


#: One class of each kind runs in the quick suite, through the installed `generate` script;
#: every class runs in CI (slow), the others through the same entry point in this process
#: (each script start costs 2-3 s of imports).
QUICK = {"leading underscore (C99 7.1.3)", "ST keyword, any case", "a file q31 writes",
         "same after upper-casing", "CODESYS section", "an internal variable of the block"}


@pytest.mark.parametrize("case", [c if c in QUICK else pytest.param(c, marks=pytest.mark.slow)
                                  for c in CASES])
def test_a_bad_name_is_refused_in_one_line(case, tmp_path):
    names, message = CASES[case]
    (tmp_path / "c.toml").write_text(_toml(names))
    argv = ["--target", "all", "--config", "c.toml", "--out", "o"]
    if case in QUICK:
        command = shutil.which("generate")
        assert command, "the console script `generate` is not installed (pip install -e .)"
        result = subprocess.run([command, *argv], cwd=tmp_path, capture_output=True, text=True,
                                check=False)
    else:
        result = in_process(argv, tmp_path, generate.main)
    status, err = result.returncode, result.stderr
    assert status == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and message in lines[0], lines
    assert "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_the_derived_names_cover_every_generated_identifier():
    """Each identifier that starts with an estimator's name, in every generated file, is one
    of the identifiers the name check derives (so a collision cannot hide elsewhere)."""
    for name in ESTIMATOR_NAMES.values():
        derived = set(c_identifiers(name)) | {i.upper() for i in st_identifiers(name)}
        for path in sorted(GENERATED.glob("*/*")):
            if path.suffix == ".xml":
                continue
            text = re.sub(r"\(\*.*?\*\)|/\*.*?\*/", "", path.read_text(), flags=re.S)
            text = text.replace(f'"{name}.h"', "")  # the include of its own header
            found = set(re.findall(rf"\b{name}\w*|\b{name.upper()}\w*", text, flags=re.I))
            for identifier in found:
                folded = identifier if path.suffix in (".c", ".h") else identifier.upper()
                assert folded in derived, (path, identifier)
        assert {p.name for p in GENERATED.glob(f"*/{name}*")} == set(file_names(name))


#: Names close to a refused one that the check accepts: each must make a block and a test
#: bench blark parses (TwinCAT's grammar).
ACCEPTED_CORNERS = ("ldx", "stx", "ltimer", "var_stats", "persistent_obs", "adr_obs",
                    "real_to", "to_realx", "params_obs", "chi_bar_obs", "passed_obs")


@pytest.mark.parametrize("name", ACCEPTED_CORNERS)
def test_an_accepted_corner_case_parses_in_blark(name):
    from blark import parse_source_code

    from codegen.config.names import check_name
    from firmware_sim.runners.st_executor import _parser

    assert check_name("sta.name", name, "test") == name
    source = (f"FUNCTION_BLOCK {name}\nVAR_INPUT x : REAL; END_VAR\nVAR_OUTPUT y : REAL; "
              f"END_VAR\ny := x;\nEND_FUNCTION_BLOCK\nPROGRAM {name}_testbench\nVAR "
              f"observer : {name}; END_VAR\nobserver(x := REAL#1.0);\nEND_PROGRAM\n")
    result = parse_source_code(source, parser=_parser())
    assert result.exception is None, result.exception
