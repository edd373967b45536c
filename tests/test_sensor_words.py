"""Sensor words (issue 23, part 3): the header's configuration macros, the count maps of
[sensors], and a recording in 16-bit counts estimated as well as in SI."""

from __future__ import annotations

import re

from codegen.config import load_config
from codegen.generate import generate


def test_every_header_names_its_rate_and_digest(tmp_path) -> None:
    config = load_config(None)
    generate(config, tmp_path, ["float32", "float64", "q31"])
    headers = sorted(tmp_path.rglob("*_observer.h"))
    assert len(headers) == 6
    for header in headers:
        text = header.read_text()
        upper = header.stem.upper()
        assert f"#define {upper}_SAMPLING_HZ 2000.0 " in text
        digest = re.search(rf'#define {upper}_CONFIG_DIGEST "([0-9a-f]+)"', text).group(1)
        assert digest == config.digest()
        assert f"values digest {digest}." in text
