"""The win64 binary: shipped when mingw-w64 is installed, a single warning and linux64 only when not.

The DLL's export and import tables are checked for all five project FMUs in
``tests/interop/test_interop_binaries.py``; here the packager's behaviour on both sides.
"""

from __future__ import annotations

import warnings
import zipfile

import pytest
from fmpy.validation import validate_fmu

import fmu_src.compile
from fmu_src import build_fmu
from fmu_src.errors import Win64Unavailable
from fmu_src.package import _warn_no_win64, builds_win64, fmu_guid, spec_hash
from runtime_toy import toy_spec


def test_toy_fmu_ships_a_win64_dll(toy_fmu):
    if not builds_win64():
        pytest.skip("x86_64-w64-mingw32-gcc is not installed (apt-get install gcc-mingw-w64-x86-64): "
                    "the FMUs have no binaries/win64 here")
    with zipfile.ZipFile(toy_fmu) as zf:
        names = zf.namelist()
        dll = zf.read("binaries/win64/ToyDuffing.dll")
    assert "binaries/linux64/ToyDuffing.so" in names
    assert dll[:2] == b"MZ"                      # a PE image
    assert validate_fmu(str(toy_fmu)) == []


def test_without_the_cross_compiler_linux64_only_and_one_warning(monkeypatch, tmp_path, toy_fmu):
    monkeypatch.setattr(fmu_src.compile, "WIN64_CC", "no-such-x86_64-w64-mingw32-gcc")
    _warn_no_win64.cache_clear()
    try:
        assert not builds_win64()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            a = build_fmu(toy_spec(), tmp_path)
            b = build_fmu(toy_spec("ToyDuffingTwin"), tmp_path)
        win64 = [w for w in caught if issubclass(w.category, Win64Unavailable)]
        assert len(win64) == 1, [str(w.message) for w in caught]
        assert "no binaries/win64" in str(win64[0].message)
        assert "gcc-mingw-w64-x86-64" in str(win64[0].message)
        for fmu in (a, b):
            with zipfile.ZipFile(fmu) as zf:
                assert not [n for n in zf.namelist() if n.startswith("binaries/win64")]
                assert [n for n in zf.namelist() if n.startswith("binaries/linux64/")]
        assert validate_fmu(str(a)) == []
        # the spec hash (hence the GUID) records whether a win64 binary is built
        linux_only_guid = fmu_guid(a)
    finally:
        _warn_no_win64.cache_clear()
    monkeypatch.undo()
    if builds_win64():
        assert fmu_guid(toy_fmu) != linux_only_guid
        assert spec_hash(toy_spec()) != spec_hash_without_win64(monkeypatch)


def spec_hash_without_win64(monkeypatch) -> str:
    monkeypatch.setattr(fmu_src.compile, "WIN64_CC", "no-such-x86_64-w64-mingw32-gcc")
    try:
        return spec_hash(toy_spec())
    finally:
        monkeypatch.undo()


def test_a_failing_win64_compile_is_a_build_error_and_writes_no_fmu(monkeypatch, tmp_path):
    if not builds_win64():
        pytest.skip("x86_64-w64-mingw32-gcc is not installed (apt-get install gcc-mingw-w64-x86-64)")
    from fmu_src.errors import BuildError

    monkeypatch.setattr(fmu_src.compile, "WIN64_CFLAGS",
                        (*fmu_src.compile.WIN64_CFLAGS, "-fno-such-option-for-the-test"))
    with pytest.raises(BuildError, match=r"compiling ToyDuffing\.dll failed") as info:
        build_fmu(toy_spec(), tmp_path, force=True)
    assert "x86_64-w64-mingw32-gcc" in str(info.value)
    assert "unrecognized command-line option" in str(info.value)   # the compiler's own message
    assert list(tmp_path.iterdir()) == []
