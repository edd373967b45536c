"""The PLC targets' project files: the PLCopen XML against TC6 2.01's content model (every
variable with its initial value) and the TwinCAT 3 `.TcPOU` files read as TwinCAT's format
(by lxml, and by blark's TwinCAT loader), their ST the `.st` files' own."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from lxml import etree

from codegen.targets.st.backend import TC6_NAMESPACE, TC6_NAMESPACES, split_pou
from tests.conftest import ESTIMATOR_NAMES, GENERATED
from tests.targets.st.test_target import TARGETS

SCHEMA = Path(__file__).resolve().parents[2] / "data" / "tc6_0201_subset.xsd"
TC6 = f"{{{TC6_NAMESPACE}}}"
NAMES = [n for e in ESTIMATOR_NAMES.values() for n in (e, f"{e}_testbench")]


def _schema(path: Path = SCHEMA) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(path)))


def _xml(target: str, estimator: str) -> etree._ElementTree:
    return etree.parse(str(GENERATED / target / f"{ESTIMATOR_NAMES[estimator]}.xml"))


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_the_xml_is_tc6_2_01_and_says_so(target, estimator):
    tree = _xml(target, estimator)
    schema = _schema()
    assert schema.validate(tree), schema.error_log
    assert TC6_NAMESPACE == "http://www.plcopen.org/xml/tc6_0201"
    header = tree.getroot().find(f"{TC6}fileHeader")
    assert header.get("contentDescription") == f"PLCopen TC6 XML 2.01 ({TC6_NAMESPACE})"


@pytest.mark.parametrize("mutation", [
    ("tc6_0201", "tc6_0200"),  # the other version's namespace
    ('pouType="functionBlock"', 'pouType="block"'),
    ("<type><BOOL/></type>", "<type><BOOLEAN/></type>"),
    ('companyName="smo-codegen"\n', ""),  # a required attribute
    ("</initialValue>\n", "</initialValue>\n<initialValue><simpleValue value=\"0\"/>"
                          "</initialValue>\n"),  # twice
])
def test_the_schema_refuses_what_tc6_2_01_refuses(mutation):
    text = (GENERATED / "st-real" / "sta_observer.xml").read_text()
    assert mutation[0] in text
    tree = etree.ElementTree(etree.fromstring(text.replace(mutation[0], mutation[1], 1)
                                              .encode()))
    assert not _schema().validate(tree)


@pytest.mark.skipif(not os.environ.get("SMO_TC6_XSD"),
                    reason="SMO_TC6_XSD names no copy of PLCopen's tc6_xml_v201.xsd")
@pytest.mark.parametrize("target", TARGETS)
def test_the_xml_against_the_published_schema(target):
    """Where a developer has PLCopen's published XSD (it is not shipped here), the same
    files against it."""
    schema = _schema(Path(os.environ["SMO_TC6_XSD"]))
    for estimator in ("sta", "hosm"):
        assert schema.validate(_xml(target, estimator)), schema.error_log


def _st_initial_values(text: str) -> dict[str, str]:
    """`name : TYPE := value;` of a .st file, arrays by their first element."""
    text = re.sub(r"\(\*.*?\*\)", "", text, flags=re.S)
    values = {m[0]: m[1] for m in re.findall(r"^\s*(\w+) : [\w\[\]. ]+? := ([^;\[]+);", text,
                                              re.M)}
    values.update({m[0]: m[1] for m in re.findall(
        r"^\s*(\w+) : ARRAY\[[^\]]+\] OF \w+ := \[\s*([^,\s]+)", text, re.M)})
    return values


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_every_variable_has_its_initial_value_in_both_files(target, estimator):
    root = _xml(target, estimator).getroot()
    for pou in root.iter(f"{TC6}pou"):
        st_values = _st_initial_values((GENERATED / target / f"{pou.get('name')}.st")
                                       .read_text())
        for variable in pou.iter(f"{TC6}variable"):
            name = variable.get("name")
            if variable.find(f"{TC6}type/{TC6}derived") is not None:
                assert name == "observer"  # a block instance: it has no initial value
                continue
            if variable.getparent().tag == f"{TC6}tempVars":  # IEC: no initialisation
                assert variable.find(f"{TC6}initialValue") is None and name not in st_values
                continue
            initial = variable.find(f"{TC6}initialValue")
            assert initial is not None, (pou.get("name"), name)
            simple = initial.find(f"{TC6}simpleValue")
            first = simple if simple is not None else initial.find(
                f"{TC6}arrayValue/{TC6}value/{TC6}simpleValue")
            assert first.get("value") == st_values[name], (pou.get("name"), name)


def _tcpou(target: str, name: str) -> tuple[str, etree._Element]:
    text = (GENERATED / target / f"{name}.TcPOU").read_text()
    parser = etree.XMLParser(strip_cdata=False)
    return text, etree.fromstring(text.encode(), parser)


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("name", NAMES)
def test_the_tcpou_is_twincats_object_file_holding_the_st_files_pou(target, name):
    text, root = _tcpou(target, name)
    assert root.tag == "TcPlcObject" and root.get("Version") == "1.1.0.1"
    assert re.fullmatch(r"3\.1\.\d+\.\d+", root.get("ProductVersion"))
    (pou,) = root
    assert pou.tag == "POU" and pou.get("Name") == name and pou.get("SpecialFunc") == "None"
    assert re.fullmatch(r"\{[0-9a-f]{8}(-[0-9a-f]{4}){3}-[0-9a-f]{12}\}", pou.get("Id"))
    assert [c.tag for c in pou] == ["Declaration", "Implementation"]
    (st,) = pou.find("Implementation")
    assert st.tag == "ST"
    assert "<Declaration><![CDATA[" in text and "<ST><![CDATA[" in text
    declaration, body = pou.find("Declaration").text, st.text
    comment, first, declarations, st_body = split_pou(
        (GENERATED / target / f"{name}.st").read_text())
    kind = "PROGRAM" if name.endswith("_testbench") else "FUNCTION_BLOCK"
    assert first == f"{kind} {name}"
    assert declaration == f"{first}\n{comment}\n{declarations}\n"
    assert body == st_body
    assert f"{declaration}{body}\nEND_{kind}\n" == \
        (GENERATED / target / f"{name}.st").read_text().replace(f"{comment}\n", "", 1) \
        .replace(f"{first}\n", f"{first}\n{comment}\n", 1)


def test_the_tcpou_ids_are_stable_and_distinct():
    ids = {(t, n): _tcpou(t, n)[1][0].get("Id") for t in TARGETS for n in NAMES}
    assert len(set(ids.values())) == len(NAMES)  # one per POU name, the same in both targets
    assert ids[("st-real", "sta_observer")] == ids[("st-lreal", "sta_observer")]


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_blarks_twincat_loader_reads_the_block(target, estimator):
    """blark reads .TcPOU files as TwinCAT writes them (its TcPlcObject loader) and parses
    the ST; the test bench's is the same layout with 16,000 literals more, which blark's
    parser takes minutes on (the executor reads those from the .st file)."""
    from blark.input import load_file_by_name
    from blark.parse import parse_item

    name = ESTIMATOR_NAMES[estimator]
    (item,) = load_file_by_name(GENERATED / target / f"{name}.TcPOU")
    assert item.identifier == name and item.user.metadata["version"] == "1.1.0.1"
    results = [r for part in item.parts for r in parse_item(part)]
    assert [r.item.identifier for r in results] == [f"{name}/declaration",
                                                    f"{name}/implementation"]
    assert all(r.exception is None for r in results), [r.exception for r in results]
    assert results[0].item.type.name == "function_block"


SCHEMA_0200 = SCHEMA.with_name("tc6_0200_subset.xsd")


def _without_comments(path: Path) -> str:
    return re.sub(r"<!--.*?-->", "", path.read_text(), flags=re.S)


def test_the_two_subsets_differ_in_the_namespace_alone():
    """The 2.00 subset is the 2.01 content model in 2.00's namespace (docs/plc.md)."""
    assert _without_comments(SCHEMA_0200) == _without_comments(SCHEMA).replace(
        TC6_NAMESPACES["2.01"], TC6_NAMESPACES["2.00"])
    assert TC6_NAMESPACES["2.00"] in SCHEMA_0200.read_text()


@pytest.mark.parametrize("target", TARGETS)
def test_plcopen_2_00_writes_the_same_xml_in_its_namespace(tmp_path, target):
    """`generate --plcopen 2.00`: valid against the 2.00 subset and refused by the 2.01 one
    (and the 2.01 file the other way round); apart from the namespace, the description and
    the regenerate line (which names the option) the bytes are the 2.01 file's."""
    from tests.cli.helpers import in_process

    done = in_process(["generate", "--target", target, "--plcopen", "2.00", "--out",
                       str(tmp_path)], tmp_path)
    assert done.returncode == 0, done.stderr
    for estimator in ("sta", "hosm"):
        name = ESTIMATOR_NAMES[estimator]
        text = (tmp_path / target / f"{name}.xml").read_text()
        old = (GENERATED / target / f"{name}.xml").read_text()
        tree = etree.ElementTree(etree.fromstring(text.encode()))
        assert _schema(SCHEMA_0200).validate(tree), _schema(SCHEMA_0200).error_log
        assert not _schema().validate(tree)
        assert not _schema(SCHEMA_0200).validate(_xml(target, estimator))
        header = tree.getroot().find(f"{{{TC6_NAMESPACES['2.00']}}}fileHeader")
        assert header.get("contentDescription") == (
            f"PLCopen TC6 XML 2.00 ({TC6_NAMESPACES['2.00']})")
        regenerate = f"Regenerate with: generate --target {target}"
        assert f"{regenerate} --plcopen 2.00\n" in text
        assert text.replace(TC6_NAMESPACES["2.00"], TC6_NAMESPACES["2.01"]).replace(
            "XML 2.00", "XML 2.01").replace(" --plcopen 2.00", "") == old
        for other in ("st", "TcPOU"):  # the other files do not change
            assert ((tmp_path / target / f"{name}.{other}").read_text()
                    == (GENERATED / target / f"{name}.{other}").read_text())


def test_plcopen_needs_a_plc_target(tmp_path):
    from tests.cli.helpers import in_process, one_line_refusal

    line = one_line_refusal(in_process(["generate", "--target", "q31", "--plcopen", "2.00",
                                        "--out", str(tmp_path / "o")], tmp_path))
    assert "--plcopen" in line and not (tmp_path / "o").exists()
