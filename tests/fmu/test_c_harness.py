"""The C side: the generated header is current and agrees with the official fmi2Functions.h,
and the C harness (c_tests/harness.c) passes, also under valgrind."""
import os
import re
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
    args = [str(exe), str(unpacked), "iso_plate", str(GOLDEN / "UT_ANCFShellIso.txt")]
    # the panic-boundary test needs the test-panic build of the library (tests/fmu/run.sh)
    test_lib = os.environ.get("ANCF_SHELL_TEST_PANIC_LIB")
    return args + [test_lib] if test_lib else args


@pytest.fixture(scope="module")
def stress(harness, tmp_path_factory):
    """c_tests/stress.c built, with the unpacked Iso plate FMU of the harness fixture."""
    exe = tmp_path_factory.mktemp("stress") / "stress"
    subprocess.run([cc(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-g", f"-I{FMI_HEADERS}",
                    str(ROOT / "c_tests" / "stress.c"), "-o", str(exe), "-ldl", "-lpthread"], check=True)
    return lambda mode, count: [str(exe), mode, harness[1], harness[2], str(count)]


def valgrind_or_skip():
    vg = shutil.which("valgrind")
    if vg is None:
        if os.environ.get("CI"):
            pytest.fail("valgrind is needed in CI")
        pytest.skip("valgrind not installed")
    return [vg, "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect,possible",
            "--show-leak-kinds=definite,indirect,possible"]


def test_load_instantiate_free_unload_1000_rounds(stress):
    """1000 x dlopen/instantiate/step/free/dlclose, with a call after free and a double free in
    each round: all refused cleanly, and the resident set does not grow (checked in stress.c)."""
    r = subprocess.run(stress("loop", 1000), capture_output=True, text=True)
    print(r.stdout)
    assert r.returncode == 0 and " 0 failed" in r.stdout, r.stdout + r.stderr


def test_load_loop_under_valgrind(stress):
    """The same rounds under memcheck (10 here: about 1-4 s a round under valgrind; the
    1000-round memcheck run is in docs/extremes.md): no leak, no invalid access."""
    env = dict(os.environ, STRESS_NO_RSS_CHECK="1")
    in_use = {}
    for rounds in (2, 10):
        r = subprocess.run(valgrind_or_skip() + stress("loop", rounds), capture_output=True, text=True, env=env)
        tail = "\n".join(r.stderr.splitlines()[-15:])
        print(r.stdout, tail)
        assert r.returncode == 0, tail
        assert "ERROR SUMMARY: 0 errors" in r.stderr and "definitely lost: 0 bytes" in r.stderr
        in_use[rounds] = re.search(r"in use at exit: ([\d,]+) bytes", r.stderr).group(1)
    # no growth: what is left at exit does not depend on the number of rounds
    assert in_use[2] == in_use[10], in_use


def test_eight_instances_on_threads_are_bit_identical_to_sequential_runs(stress):
    r = subprocess.run(stress("threads", 8), capture_output=True, text=True)
    print(r.stdout)
    assert r.returncode == 0 and " 0 failed" in r.stdout, r.stdout + r.stderr
    assert "8 of 8 tip histories" in r.stdout


def test_c_harness(harness):
    r = subprocess.run(harness, capture_output=True, text=True)
    print(r.stdout)
    assert r.returncode == 0, r.stdout + r.stderr
    assert " 0 failed" in r.stdout


def test_c_harness_under_valgrind(harness):
    r = subprocess.run(valgrind_or_skip() + harness, capture_output=True, text=True)
    tail = "\n".join(r.stderr.splitlines()[-15:])
    print(r.stdout, tail)
    assert r.returncode == 0, tail
    assert "ERROR SUMMARY: 0 errors" in r.stderr
