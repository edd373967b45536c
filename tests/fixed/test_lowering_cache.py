"""$SMO_LOWERING_CACHE (codegen/fixed/lowering_cache.py): a lowering read back is the one
computed, as objects of the reader's own; a change of the generator's source, an entry that
cannot be read, or a lowering that raises is computed again; unset, nothing is kept."""

from __future__ import annotations

import pickle

import pytest

from codegen.fixed import lowering_cache
from codegen.fixed.lowering_cache import CACHE_VARIABLE, reused

CALLS: list[tuple] = []


def _lowering(program: str, width: int) -> dict[str, list]:
    """A stand-in for lower_program: counts its calls, returns a mutable result."""
    CALLS.append((program, width))
    if width < 0:
        raise ValueError("refused")
    return {"ops": [program] * width}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    CALLS.clear()
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "lowerings"))
    return tmp_path / "lowerings"


def test_an_equal_call_reads_the_result_kept_as_a_copy_of_its_own(cache):
    first = reused(_lowering, "sta", 3)
    first["ops"].append("changed by its caller")
    second = reused(_lowering, "sta", 3)
    assert second == {"ops": ["sta"] * 3} and CALLS == [("sta", 3)]
    assert reused(_lowering, "sta", 4) == {"ops": ["sta"] * 4}
    assert CALLS == [("sta", 3), ("sta", 4)]
    assert len(list(cache.glob("*.pickle"))) == 2 and not list(cache.glob(".*"))


def test_another_generator_source_computes_again(cache, monkeypatch):
    reused(_lowering, "sta", 3)
    monkeypatch.setattr(lowering_cache, "source_digest", lambda: "an edited lowering")
    reused(_lowering, "sta", 3)
    assert CALLS == [("sta", 3), ("sta", 3)]


def test_the_digest_covers_the_sources_and_versions():
    lowering_cache.source_digest.cache_clear()
    digest = lowering_cache.source_digest()
    assert len(digest) == 64 and digest == lowering_cache.source_digest()


def test_an_entry_that_cannot_be_read_is_computed_and_replaced(cache):
    reused(_lowering, "hosm", 2)
    (entry,) = cache.glob("*.pickle")
    entry.write_bytes(b"\x80\x05 cut short")
    assert reused(_lowering, "hosm", 2) == {"ops": ["hosm"] * 2}
    assert len(CALLS) == 2 and pickle.loads(entry.read_bytes()) == {"ops": ["hosm"] * 2}


def test_a_lowering_that_raises_is_not_kept(cache):
    for _ in range(2):
        with pytest.raises(ValueError, match="refused"):
            reused(_lowering, "sta", -1)
    assert len(CALLS) == 2 and not list(cache.glob("*"))


def test_unset_keeps_nothing(tmp_path, monkeypatch):
    CALLS.clear()
    monkeypatch.delenv(CACHE_VARIABLE, raising=False)
    reused(_lowering, "sta", 1)
    reused(_lowering, "sta", 1)
    assert len(CALLS) == 2


def test_a_directory_that_cannot_be_written_only_costs_the_reuse(tmp_path, monkeypatch):
    CALLS.clear()
    blocked = tmp_path / "a file"
    blocked.write_text("")
    monkeypatch.setenv(CACHE_VARIABLE, str(blocked / "lowerings"))
    assert reused(_lowering, "sta", 1) == {"ops": ["sta"]}
    assert reused(_lowering, "sta", 1) == {"ops": ["sta"]} and len(CALLS) == 2


def test_lower_program_goes_through_it(cache, config):
    """The real lowering, kept and read back: the same ops and formats."""
    from codegen.model.estimators import build_models
    from codegen.pipeline import fixed_programs
    from codegen.program import build_program

    programs = [build_program(m) for m in build_models(config, "sta")]
    computed = fixed_programs(config, programs)
    assert len(list(cache.glob("*.pickle"))) == 1
    read = fixed_programs(config, programs)
    assert read == computed and read[0] is not computed[0]


def test_equal_arguments_made_of_other_objects_share_one_entry(cache):
    """Two equal keys, one holding one object twice and the other two equal objects (as
    two builds of one program do, depending on what sympy's caches held): one entry."""
    import sympy as sp

    shared = sp.Float(0.1) * sp.Symbol("x")
    sp.core.cache.clear_cache()  # else sympy hands back the object it already made
    again = sp.Float(0.1) * sp.Symbol("x")
    assert shared == again and shared is not again
    reused(_lowering, (shared, shared), 2)
    reused(_lowering, (shared, again), 2)
    assert len(CALLS) == 1 and len(list(cache.glob("*.pickle"))) == 1


def test_a_key_that_refers_to_itself_is_computed_and_not_kept(cache):
    looped: list = []
    looped.append(looped)
    assert reused(_lowering, looped, 2) == {"ops": [looped, looped]}
    assert len(CALLS) == 1 and not list(cache.glob("*.pickle"))


def test_lower_program_is_read_back_by_a_later_build_of_the_same_configuration(cache,
                                                                              config):
    """A second build of the same models, whose expressions share other objects than the
    first build's, reads the first build's lowering."""
    from codegen.model.estimators import build_models
    from codegen.pipeline import fixed_programs
    from codegen.program import build_program

    first = fixed_programs(config, [build_program(m) for m in build_models(config, "hosm")])
    second = fixed_programs(config, [build_program(m) for m in build_models(config, "hosm")])
    assert second == first and len(list(cache.glob("*.pickle"))) == 1


def test_a_result_that_cannot_be_pickled_is_returned_and_not_kept(cache):
    result = reused(lambda width: (lambda: width), 2)
    assert result() == 2 and not list(cache.glob("*"))


def test_an_interrupted_write_leaves_no_part_file(cache, monkeypatch):
    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(lowering_cache.os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        reused(_lowering, "sta", 2)
    assert not list(cache.glob(".*")) and not list(cache.glob("*.pickle"))
