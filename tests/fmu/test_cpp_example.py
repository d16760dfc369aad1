"""Linking from C/C++: scripts/install.sh into a temporary prefix, then the C++17 example
(examples/cpp) built against the installed files only, with CMake (find_package(ancf_shell))
and with pkg-config, both with -Wall -Wextra -pedantic -Werror. Each build steps the Iso plate
FMU through the FMI 2.0 API of the installed library; its tip.z after every step equals the
CLI's after the same steps, to the last bit."""
import os
import shlex
import shutil
import subprocess
import zipfile

import pytest
from conftest import ROOT, cli_run

STEPS = 10
WARNINGS = ["-Wall", "-Wextra", "-pedantic", "-Werror"]
INSTALLED = ["include/ancf_shell.h", "include/ancf_shell_fmi2_types.h", "include/ancf_shell_fmi3_types.h", "lib/libancf_shell.so",
             "lib/cmake/ancf_shell/ancf_shellConfig.cmake", "lib/cmake/ancf_shell/ancf_shellConfigVersion.cmake",
             "lib/pkgconfig/ancf_shell.pc"]


def tool(*names):
    for n in names:
        if shutil.which(n):
            return shutil.which(n)
    pytest.skip(f"{names[0]} not installed")


@pytest.fixture(scope="module")
def prefix(tmp_path_factory):
    """The installation (the library of ANCF_SHELL_LIB when run.sh set it, else a release build)."""
    p = tmp_path_factory.mktemp("prefix") / "ancf shell"
    r = subprocess.run(["bash", str(ROOT / "scripts" / "install.sh"), str(p)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return p


@pytest.fixture(scope="module")
def unpacked(fmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("cpp") / "iso plate"
    with zipfile.ZipFile(fmu("iso_plate")) as z:
        z.extractall(d)
    return d


def with_cmake(prefix, tmp_path):
    """The example configured with find_package(ancf_shell) and built; the imported target's
    include directory is not a system one here, so the warnings cover the installed headers."""
    cmake, build = tool("cmake"), tmp_path / "build"
    configure = [cmake, "-S", str(ROOT / "examples" / "cpp"), "-B", str(build), f"-DCMAKE_PREFIX_PATH={prefix}",
                 f"-DCMAKE_CXX_COMPILER={tool('c++', 'g++')}", f"-DCMAKE_CXX_FLAGS={' '.join(WARNINGS)}",
                 "-DCMAKE_NO_SYSTEM_FROM_IMPORTED=ON"]
    for cmd in (configure, [cmake, "--build", str(build)]):
        r = subprocess.run(cmd, capture_output=True, text=True)
        assert r.returncode == 0, r.stdout + r.stderr
    return build / "ancf_shell_example"


def with_pkg_config(prefix, tmp_path):
    """The example compiled with the flags of `pkg-config --cflags --libs ancf_shell` (the paths
    relative to the .pc file, their spaces escaped)."""
    pc = tool("pkg-config", "pkgconf")
    env = dict(os.environ, PKG_CONFIG_PATH=str(prefix / "lib" / "pkgconfig"))
    query = lambda *a: subprocess.run([pc, *a, "ancf_shell"], env=env, check=True, capture_output=True,
                                      text=True).stdout
    exe = tmp_path / "example"
    cmd = [tool("c++", "g++"), "-std=c++17", *WARNINGS, str(ROOT / "examples" / "cpp" / "main.cpp"),
           *shlex.split(query("--cflags", "--libs")), f"-Wl,-rpath,{shlex.split(query('--variable=libdir'))[0]}",
           "-o", str(exe)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return exe


def test_install_puts_every_file_in_place(prefix):
    for f in INSTALLED:
        assert (prefix / f).is_file(), f
    pc = (prefix / "lib" / "pkgconfig" / "ancf_shell.pc").read_text()
    assert "Libs: -L${libdir} -lancf_shell" in pc and "Cflags: -I${includedir}" in pc


@pytest.mark.parametrize("build", [with_cmake, with_pkg_config], ids=["cmake", "pkg-config"])
def test_cpp_example_steps_the_iso_plate_like_the_cli(build, prefix, unpacked, tmp_path):
    exe = build(prefix, tmp_path)
    r = subprocess.run([str(exe), str(unpacked), str(STEPS)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines()]
    assert [int(row[0]) for row in rows] == list(range(1, STEPS + 1))
    names, times, values = cli_run("iso_plate", tmp_path, "analysis.dynamic.t_end=0.01")
    tip_z = values[:, names.index("tip.z")]
    assert len(tip_z) == STEPS
    for k, row in enumerate(rows):
        assert float(row[1]) == times[k]
        assert float(row[2]) == tip_z[k], f"step {k + 1}: {row[2]} vs the CLI's {tip_z[k]!r}"


def test_cpp_example_explains_a_wrong_directory(prefix, tmp_path):
    exe = with_pkg_config(prefix, tmp_path)
    r = subprocess.run([str(exe), str(tmp_path / "missing")], capture_output=True, text=True)
    assert r.returncode == 1 and "modelDescription.xml" in r.stderr
    assert subprocess.run([str(exe)], capture_output=True).returncode == 2
