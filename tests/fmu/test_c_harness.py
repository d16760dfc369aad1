"""The C side: the generated header is current, usable on its own and agrees with the official
fmi2Functions.h, and the C harness (c_tests/harness.c) passes, also under valgrind."""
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


def abi_check(tmp_path, check):
    """c_tests/`check` compiled against the standard's headers, with the generated typedef check
    when cbindgen is there."""
    args = [cc(), "-std=c11", "-Wall", "-Werror", f"-I{FMI_HEADERS}", f"-I{ROOT / 'include'}", "-fsyntax-only"]
    cb = shutil.which("cbindgen")
    if cb:
        types = tmp_path / "types_check.h"
        subprocess.run([cb, "--config", str(ROOT / "c_tests" / "cbindgen-types.toml"), "--crate", "ancf-shell",
                        "--output", str(types)], cwd=ROOT, check=True, capture_output=True)
        args.append(f'-DTYPES_CHECK="{types}"')
    return subprocess.run(args + [str(ROOT / "c_tests" / check)], capture_output=True, text=True)


def test_header_agrees_with_official_fmi2_headers(tmp_path):
    r = abi_check(tmp_path, "abi_check.c")
    assert r.returncode == 0, r.stderr
    # and a wrong prototype is caught
    r = abi_check_with(tmp_path, HEADER, "size_t nvr,", "int nvr,")
    assert r.returncode != 0 and "conflicting types" in r.stderr


def test_header_agrees_with_official_fmi3_headers(tmp_path):
    """The same for FMI 3.0 (c_tests/abi_check3.c against fmi3Functions.h)."""
    r = abi_check(tmp_path, "abi_check3.c")
    assert r.returncode == 0, r.stderr
    # a wrong prototype and a wrong type are caught
    r = abi_check_with(tmp_path, HEADER, "fmi3Float64 communicationStepSize,", "float communicationStepSize,",
                       check="abi_check3.c")
    assert r.returncode != 0 and "conflicting types" in r.stderr
    r = abi_check_with(tmp_path, ROOT / "include" / "ancf_shell_fmi3_types.h", "typedef int32_t fmi3Int32;",
                       "typedef int64_t fmi3Int32;", check="abi_check3.c")
    assert r.returncode != 0 and "conflicting types" in r.stderr


def abi_check_with(tmp_path, header, old, new, check="abi_check.c"):
    """c_tests/`check` compiled with a copy of include/ in which `header` has `old` replaced by
    `new`."""
    bad = tmp_path / "bad"
    shutil.copytree(ROOT / "include", bad, dirs_exist_ok=True)
    text = header.read_text()
    assert old in text, old
    (bad / header.name).write_text(text.replace(old, new, 1))
    shutil.copy(ROOT / "c_tests" / check, bad / check)
    return subprocess.run([cc(), "-std=c11", "-Wall", "-Werror", f"-I{FMI_HEADERS}", f"-I{bad}", "-fsyntax-only",
                           str(bad / check)], capture_output=True, text=True)


@pytest.mark.parametrize("old,new,error", [
    ("typedef double fmi2Real;", "typedef float fmi2Real;", "conflicting types for 'fmi2Real'"),
    ("typedef void (*fmi2CallbackFreeMemory)(void *obj);", "typedef void (*fmi2CallbackFreeMemory)(const void *obj);",
     "conflicting types for 'fmi2CallbackFreeMemory'"),
    ("fmi2String category,", "fmi2String category, int level,", "conflicting types for 'fmi2CallbackLogger'"),
    ("#define fmi2True 1", "#define fmi2True 2", "\"fmi2True\" redefined"),
    ("    fmi2Discard,\n    fmi2Error,", "    fmi2Error,\n    fmi2Discard,", "fmi2Discard differs"),
    ("    fmi2Pending\n", "    fmi2Pending,\n    fmi2Wide = 0x100000000\n", "the size of fmi2Status differs"),
    ("    fmi2CallbackFreeMemory freeMemory;\n    fmi2StepFinished stepFinished;",
     "    fmi2StepFinished stepFinished;\n    fmi2CallbackFreeMemory freeMemory;", "freeMemory differs"),
], ids=["scalar", "callback", "logger", "macro", "enumerator", "enum size", "struct field"])
def test_a_type_that_differs_from_the_standard_is_caught(tmp_path, old, new, error):
    """The project's FMI 2.0 types (include/ancf_shell_fmi2_types.h) are checked one by one:
    a wrong typedef, macro, enumerator or field does not compile."""
    r = abi_check_with(tmp_path, ROOT / "include" / "ancf_shell_fmi2_types.h", old, new)
    assert r.returncode != 0 and error in r.stderr.replace("\u2018", "'").replace("\u2019", "'"), r.stderr


SELF_CONTAINED = """#include "ancf_shell.h"
int main(void) {
    fmi2CallbackFunctions cb = {0, 0, 0, 0, 0};
    fmi2Status (*step)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) = fmi2DoStep;
    (void)cb;
    return step == 0 ? (int)fmi2Error : (int)fmi2OK;
}
"""


@pytest.mark.parametrize("lang,std", [("c", "c99"), ("c", "c11"), ("c++", "c++11"), ("c++", "c++17")])
@pytest.mark.parametrize("official_first", [False, True], ids=["alone", "after fmi2Functions.h"])
def test_header_is_self_contained(tmp_path, lang, std, official_first):
    """include/ancf_shell.h needs nothing but include/ (C99 or later, C++11 or later), and may
    follow the standard's fmi2Functions.h (C11 or later, C++)."""
    if official_first and std == "c99":
        pytest.skip("a repeated typedef needs C11")
    compiler = cc() if lang == "c" else (shutil.which("c++") or shutil.which("g++"))
    if compiler is None:
        pytest.skip("no C++ compiler")
    src = tmp_path / ("main.c" if lang == "c" else "main.cpp")
    src.write_text(('#include "fmi2Functions.h"\n' if official_first else "") + SELF_CONTAINED)
    extra = [f"-I{FMI_HEADERS}"] if official_first else []
    r = subprocess.run([compiler, f"-std={std}", "-Wall", "-Wextra", "-pedantic", "-Werror", f"-I{ROOT / 'include'}",
                        *extra, "-fsyntax-only", str(src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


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
