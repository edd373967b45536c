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
