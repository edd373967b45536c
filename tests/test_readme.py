"""README stays true: its configuration table is the schema's, its firmware example compiles."""

from __future__ import annotations

import re
import subprocess

from codegen.config.schema import reference_table
from tests.conftest import GENERATED, ROOT
from tests.test_compile import STRICT

README = (ROOT / "README.md").read_text()


def test_configuration_table_matches_the_schema():
    table = re.search(r"<!-- config-table:.*?-->\n(.*?)\n<!-- /config-table -->", README, re.S)
    assert table, "README lost its config-table markers"
    assert table.group(1) == reference_table(), "update README from reference_table()"


def test_firmware_example_compiles_against_generated_float32(tmp_path):
    example = re.search(r"<!-- firmware-example:.*?-->\n```c\n(.*?)```", README, re.S)
    assert example, "README lost its firmware example"
    source = tmp_path / "firmware.c"
    source.write_text(example.group(1))
    result = subprocess.run(["cc", *STRICT, f"-I{GENERATED / 'float32'}", "-c", str(source),
                             "-o", str(tmp_path / "firmware.o")],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr


def test_quick_start_commands_are_the_ones_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'python3 -m pip install -e . && generate --target all' in README
    assert 'python3 -m pip install -e ".[test]" && python3 -m pytest' in README
    assert 'python3 -m pip install --quiet -e ".[test]"' in ci and "python3 -m pytest" in ci


def test_custom_friction_example_runs(tmp_path, monkeypatch):
    example = re.search(r"### Your own friction law.*?```python\n(.*?)```", README, re.S)
    assert example, "README lost its friction-law example"
    monkeypatch.chdir(tmp_path)
    exec(compile(example.group(1), "README.md", "exec"), {})
    assert (tmp_path / "my_generated" / "float32" / "sta_observer.c").is_file()


def _explain_sample() -> list[str]:
    block = re.search(r"```\n\$ generate --target q31 --estimator sta --explain\n(.*?)```",
                      README, re.S)
    assert block, "README lost its --explain sample"
    return block.group(1).splitlines()


def test_explain_sample_is_what_the_tool_prints(tmp_path, capsys):
    """Every row the sample shows is a row the tool prints today, and so are its counts."""
    from codegen.cli.generate import main

    assert main(["--target", "q31", "--estimator", "sta", "--explain", "--out",
                 str(tmp_path)]) == 0
    printed = capsys.readouterr().out.splitlines()
    sample = _explain_sample()
    rows = [line for line in sample if re.match(r"  (input|state|output) ", line)]
    assert len(rows) >= 5
    for line in [sample[0], *rows]:
        assert line in printed, f"README shows a row the tool no longer prints:\n{line}"
    operations = next(line for line in printed if line.startswith("  one step: "))
    shown = next(line for line in sample if line.startswith("  one step: "))
    for token in re.findall(r"\d+ operations|[a-z_]+ \d+", shown):
        assert token in operations, (token, operations)
    decisions = re.search(r"the (\d+) decisions", " ".join(sample)).group(1)
    assert f"the {decisions} decisions" in " ".join(printed)


def test_the_scenario_load_ranges_quoted_are_the_simulated_ones():
    from tests.conftest import paper_scenario

    trapezoid, saw = (paper_scenario(n).truth["F"] for n in ("trapezoid", "saw"))
    assert round(float(trapezoid.max()) / 1e3) == 3 and round(float(-trapezoid.min()) / 1e3) == 3
    assert round(float(saw.min()) / 1e3, 1) == -1.6 and round(float(saw.max()) / 1e3, 1) == 4.0
    assert "±3 kN trapezoid" in README and "from\n−1.6 to +4 kN" in README
