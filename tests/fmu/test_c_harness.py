"""The C side: the generated header is current and agrees with the official fmi2Functions.h,
and the C harness (c_tests/harness.c) passes, also under valgrind."""
import os
import pathlib
import shutil
import subprocess
import zipfile

import pytest

import fmpy
from conftest import GOLDEN, ROOT

FMI_HEADERS = pathlib.Path(fmpy.__file__).parent / "c-code"
HEADER = ROOT / "include" / "ancf_shell.h"


def cc():
    c = shutil.which("cc") or shutil.which("gcc")
    if c is None:
        pytest.skip("no C compiler")
    return c


def test_header_is_current(tmp_path):
    cb = shutil.which("cbindgen")
    if cb is None:
        if os.environ.get("CI"):
            pytest.fail("cbindgen is needed in CI to check include/ancf_shell.h")
        pytest.skip("cbindgen not installed (cargo install cbindgen --version =0.29.4 --locked)")
    out = tmp_path / "ancf_shell.h"
    subprocess.run([cb, "--config", str(ROOT / "cbindgen.toml"), "--crate", "ancf-shell", "--output", str(out)],
                   cwd=ROOT, check=True, capture_output=True)
    assert out.read_text() == HEADER.read_text(), "include/ancf_shell.h is stale: regenerate it with cbindgen"


def test_header_agrees_with_official_fmi2_headers(tmp_path):
    args = [cc(), "-std=c11", "-Wall", "-Werror", f"-I{FMI_HEADERS}", f"-I{ROOT / 'include'}", "-fsyntax-only"]
    cb = shutil.which("cbindgen")
    if cb:
        types = tmp_path / "types_check.h"
        subprocess.run([cb, "--config", str(ROOT / "c_tests" / "cbindgen-types.toml"), "--crate", "ancf-shell",
                        "--output", str(types)], cwd=ROOT, check=True, capture_output=True)
        args.append(f'-DTYPES_CHECK="{types}"')
    r = subprocess.run(args + [str(ROOT / "c_tests" / "abi_check.c")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    # and a wrong prototype is caught
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "ancf_shell.h").write_text(HEADER.read_text().replace("size_t nvr,", "int nvr,", 1))
    shutil.copy(ROOT / "c_tests" / "abi_check.c", bad / "abi_check.c")
    r = subprocess.run([cc(), "-std=c11", f"-I{FMI_HEADERS}", f"-I{bad}", "-fsyntax-only", str(bad / "abi_check.c")],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "conflicting types" in r.stderr


@pytest.fixture(scope="module")
def harness(fmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("c")
    exe = d / "harness"
    subprocess.run([cc(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-g", f"-I{FMI_HEADERS}",
                    str(ROOT / "c_tests" / "harness.c"), "-o", str(exe), "-ldl", "-lm"], check=True)
    unpacked = d / "iso plate {x}"  # a space and braces: the resource URI must be percent-decoded
    with zipfile.ZipFile(fmu("iso_plate")) as z:
        z.extractall(unpacked)
    os.chmod(unpacked / "binaries" / "linux64" / "iso_plate.so", 0o755)
    return [str(exe), str(unpacked), "iso_plate", str(GOLDEN / "UT_ANCFShellIso.txt")]


def test_c_harness(harness):
    r = subprocess.run(harness, capture_output=True, text=True)
    print(r.stdout)
    assert r.returncode == 0, r.stdout + r.stderr
    assert " 0 failed" in r.stdout


def test_c_harness_under_valgrind(harness):
    vg = shutil.which("valgrind")
    if vg is None:
        if os.environ.get("CI"):
            pytest.fail("valgrind is needed in CI")
        pytest.skip("valgrind not installed")
    r = subprocess.run([vg, "--error-exitcode=99", "--leak-check=full",
                        "--errors-for-leak-kinds=definite,indirect,possible",
                        "--show-leak-kinds=definite,indirect,possible"] + harness, capture_output=True, text=True)
    tail = "\n".join(r.stderr.splitlines()[-15:])
    print(r.stdout, tail)
    assert r.returncode == 0, tail
    assert "ERROR SUMMARY: 0 errors" in r.stderr
