"""The win64 binary of every FMU, run where it will run: under wine (Debian's wine64).

(a) tests/windows/fmi_master.c, one C master built twice (mingw-w64 for win64, gcc for linux64),
    runs example 4, figure 8 (fmi2Discard) and a hostile subset on the DLL under wine and on the
    .so natively: the outputs (every double as its 64 bits) must be equal.
(b) The project's own master cross-compiled as pendulum-fmu.exe runs every .fmu and the .ssp
    under wine: its CSVs must equal the linux64 master's (times, rows and exit status exactly;
    values to a few ulp, since the C runtimes' sin/cos may differ in the last bit).
(c) pendulum-fmu.exe on an FMU that is not ours (tools/tests/foreign/Counter.c, built for both
    platforms): its logger shim (tools/src/master/logger.c, built by mingw-w64) formats the
    FMU's printf-style messages as the linux64 master does.

Wine 8.0 lacks bcryptprimitives.dll (Windows 10+ has it; Rust's std imports ProcessPrng from it):
a test-only shim (tests/windows/bcryptprimitives_shim.c) is put beside the test executables, never
into an FMU. tests/run.sh installs wine64 and the cross toolchain and exports with
`--platform linux64 --platform win64` before pytest.
"""

import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import MODELS, REPO_ROOT

FMU_DIR = REPO_ROOT / "target" / "fmu"
NATIVE_MASTER = REPO_ROOT / "target" / "release" / "pendulum-fmu"
SOURCES = REPO_ROOT / "tests" / "windows"
FOREIGN = REPO_ROOT / "tools" / "tests" / "foreign"
# System DLLs of Windows 10+ (and the mingw C runtime msvcrt.dll, part of Windows).
SYSTEM_DLLS = {"kernel32.dll", "ntdll.dll", "msvcrt.dll", "bcryptprimitives.dll", "userenv.dll",
               "ws2_32.dll", "advapi32.dll", "api-ms-win-core-synch-l1-2-0.dll"}


def wine_binary():
    for candidate in (os.environ.get("WINE"), "/usr/lib/wine/wine64", shutil.which("wine64"), shutil.which("wine")):
        if candidate and Path(candidate).is_file():
            return candidate
    pytest.fail("wine is missing: `apt-get install wine64` (tests/run.sh does it)", pytrace=False)


def tool(name):
    path = shutil.which(name)
    if not path:
        pytest.fail(f"{name} is missing: scripts/install-win64-toolchain.sh installs it", pytrace=False)
    return path


def windows_path(path):
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


@pytest.fixture(scope="session")
def wine(tmp_path_factory):
    """A function running a Windows executable under wine in a fresh prefix (argv as given)."""
    binary = wine_binary()
    env = dict(os.environ, WINEPREFIX=str(tmp_path_factory.mktemp("wineprefix")), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")

    def run(exe, *args, check=True):
        done = subprocess.run([binary, str(exe), *map(str, args)], capture_output=True, text=True,
                              env=env, timeout=300)
        if check:
            assert done.returncode == 0, f"{exe} {args} under wine: exit {done.returncode}\n{done.stderr}"
        return done

    return run


@pytest.fixture(scope="session")
def windows_bin(tmp_path_factory):
    """A folder with fmi_master.exe, pendulum-fmu.exe and the test-only bcryptprimitives shim."""
    folder = tmp_path_factory.mktemp("win64-bin")
    gcc = tool("x86_64-w64-mingw32-gcc")
    subprocess.run([gcc, "-O2", "-Wall", "-Werror", "-o", folder / "fmi_master.exe", SOURCES / "fmi_master.c"],
                   check=True)
    subprocess.run([gcc, "-O2", "-shared", "-o", folder / "bcryptprimitives.dll",
                    SOURCES / "bcryptprimitives_shim.c", "-ladvapi32"], check=True)
    build = subprocess.run(["bash", REPO_ROOT / "scripts" / "build-fmu-library.sh", "win64-exe"],
                           capture_output=True, text=True, timeout=1800)
    assert build.returncode == 0, build.stderr
    shutil.copy(build.stdout.strip().splitlines()[-1], folder / "pendulum-fmu.exe")
    return folder


@pytest.fixture(scope="session")
def native_c_master(tmp_path_factory):
    exe = tmp_path_factory.mktemp("linux64-bin") / "fmi_master"
    subprocess.run(["gcc", "-O2", "-Wall", "-Werror", "-o", exe, SOURCES / "fmi_master.c", "-ldl", "-lm"],
                   check=True)
    return exe


def fmu_path(model):
    path = FMU_DIR / f"{model}.fmu"
    assert path.is_file(), f"{path} is missing: run `cargo run --release -- export --platform linux64 --platform win64`"
    return path


@pytest.fixture(scope="session")
def unpacked_closed_loop(tmp_path_factory):
    folder = tmp_path_factory.mktemp("InvertedPendulumLqr")
    with zipfile.ZipFile(fmu_path("InvertedPendulumLqr")) as z:
        z.extractall(folder)
    guid = re.search(r'guid="([^"]+)"', (folder / "modelDescription.xml").read_text()).group(1)
    return folder, guid


@pytest.mark.parametrize("model", MODELS)
def test_every_fmu_carries_linux64_and_win64_and_never_the_shim(model):
    with zipfile.ZipFile(fmu_path(model)) as z:
        names = set(z.namelist())
    assert f"binaries/linux64/{model}.so" in names
    assert f"binaries/win64/{model}.dll" in names
    assert sum(n.endswith("modelDescription.xml") for n in names) == 1
    assert not [n for n in names if "bcryptprimitives" in n.lower()], names
    assert "documentation/licenses/mingw-w64-runtime.txt" in names


@pytest.mark.parametrize("model", MODELS)
def test_win64_dll_exports_the_fmi_functions_and_imports_system_dlls_only(model, tmp_path):
    with zipfile.ZipFile(fmu_path(model)) as z:
        dll = Path(z.extract(f"binaries/win64/{model}.dll", tmp_path))
    dump = subprocess.run([tool("x86_64-w64-mingw32-objdump"), "-p", dll], check=True, capture_output=True,
                          text=True).stdout
    assert "file format pei-x86-64" in dump
    imports = {name.lower() for name in re.findall(r"DLL Name: (\S+)", dump)}
    assert imports and imports <= SYSTEM_DLLS, f"non-system imports: {imports - SYSTEM_DLLS}"
    exports = set(re.findall(r"\]\s+(fmi2\w+)$", dump, re.MULTILINE))
    assert len(exports) == 44, sorted(exports)


def test_c_master_gets_the_same_bits_from_win64_under_wine_as_from_linux64(
        unpacked_closed_loop, windows_bin, native_c_master, wine):
    folder, guid = unpacked_closed_loop
    linux = subprocess.run([native_c_master, folder / "binaries/linux64/InvertedPendulumLqr.so", guid,
                            (folder / "resources").as_uri()], check=True, capture_output=True, text=True).stdout
    windows = wine(windows_bin / "fmi_master.exe", windows_path(folder / "binaries/win64/InvertedPendulumLqr.dll"),
                   guid, "file:///" + windows_path(folder / "resources").replace("\\", "/")).stdout
    assert windows.replace("\r\n", "\n") == linux
    lines = dict(line.split(" ", 1) for line in linux.splitlines() if not line.startswith("hostile"))
    assert lines["example4"].startswith("status=0 steps=1000 ")
    # Figure 8: the pendulum falls, the FMU answers fmi2Discard (2) and reports itself terminated.
    assert re.match(r"status=2 steps=\d+ terminated=1 ", lines["figure8"]), lines["figure8"]
    hostile = dict(line.split(" ", 1)[1].split("=") for line in linux.splitlines() if line.startswith("hostile"))
    assert hostile.pop("null_guid_instantiate") == "NULL"
    assert hostile.pop("messages_logged") == "yes"
    assert hostile and all(status == "3" for status in hostile.values()), hostile  # fmi2Error, no crash


SIMULATIONS = {
    "InvertedPendulum": ["--set", "theta=0.3", "--set", "F=0.2"],
    "LqrController": ["--set", "theta=0.2"],
    "InvertedPendulumLqr": [],
    "figure8": ["--set", "x=0", "--set", "x_dot=0", "--set", "theta=1.5"],
}


@pytest.mark.parametrize("case", [*SIMULATIONS, "ssp"])
def test_simulate_exe_under_wine_writes_the_csv_of_the_linux64_master(case, windows_bin, wine, tmp_path):
    if case == "ssp":
        source, extra = FMU_DIR / "InvertedPendulumLqr.ssp", []
    else:
        source, extra = fmu_path("InvertedPendulumLqr" if case == "figure8" else case), SIMULATIONS[case]
    assert source.is_file(), source
    assert NATIVE_MASTER.is_file(), f"{NATIVE_MASTER} is missing: cargo build --release"
    linux_csv, windows_csv = tmp_path / "linux64.csv", tmp_path / "win64.csv"
    linux = subprocess.run([NATIVE_MASTER, "simulate", source, *extra, "--output", linux_csv],
                           capture_output=True, text=True, timeout=300)
    windows = wine(windows_bin / "pendulum-fmu.exe", "simulate", windows_path(source), *extra,
                   "--output", windows_path(windows_csv), check=False)
    assert windows.returncode == linux.returncode, windows.stderr
    assert linux.returncode == (1 if case == "figure8" else 0), linux.stderr
    assert len(linux_csv.read_text().splitlines()) > 100
    assert_equal_to_a_few_ulp(windows_csv, linux_csv, diverged=case == "figure8")


@pytest.fixture(scope="session")
def counter_fmu(tmp_path_factory):
    """The foreign Counter FMU with a linux64 (gcc) and a win64 (mingw-w64) binary."""
    folder = tmp_path_factory.mktemp("counter")
    so, dll, fmu = folder / "Counter.so", folder / "Counter.dll", folder / "Counter.fmu"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-o", so, FOREIGN / "Counter.c"], check=True)
    subprocess.run([tool("x86_64-w64-mingw32-gcc"), "-shared", "-O1", "-o", dll, FOREIGN / "Counter.c"],
                   check=True)
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(FOREIGN / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/Counter.so")
        z.write(dll, "binaries/win64/Counter.dll")
    return fmu


@pytest.mark.parametrize("settings, message", [
    # %d %s %g %.2f %zu %lld and a literal %: C99 formats, which msvcrt's own vsnprintf lacks.
    (["fail_at=3"], "step 3 of Counter failed at t = 0.5 (k = 2.00, 100%, 64 bytes, 1099511627776)"),
    # Longer than the shim's first buffer (512 bytes): formatted again into one of its length.
    (["fail_at=2", "fatal=true"], "step 2 is fatal:" + " " * 3000 + " end"),
])
def test_simulate_exe_formats_a_foreign_fmus_messages_as_the_linux64_master(
        settings, message, counter_fmu, windows_bin, wine):
    args = [arg for setting in settings for arg in ("--set", setting)]
    linux = subprocess.run([NATIVE_MASTER, "simulate", counter_fmu, *args], capture_output=True, text=True,
                           timeout=60)
    windows = wine(windows_bin / "pendulum-fmu.exe", "simulate", windows_path(counter_fmu), *args, check=False)
    assert linux.returncode == windows.returncode == 1, windows.stderr
    assert message in linux.stderr, linux.stderr
    assert message in windows.stderr, windows.stderr


# The DLL takes sin, cos, exp, pow and _hypot from the C runtime (msvcrt.dll; under wine, wine's),
# the .so from glibc: their last bits can differ (one value of InvertedPendulumLqr's 11 000 by one
# ulp, seen with wine 8.0). Everything else must match exactly: same header, rows, times and
# exit status, and values within ULPS units in the last place. Figure 8's last row is the last
# finite state of a diverged motion (|theta| ~ 1e152): the sine of such an angle is different in
# every C runtime (argument reduction), so that row is only checked to be finite.
ULPS = 4


def assert_equal_to_a_few_ulp(windows_csv, linux_csv, diverged):
    windows_lines, linux_lines = windows_csv.read_text().splitlines(), linux_csv.read_text().splitlines()
    assert windows_lines[0] == linux_lines[0] and len(windows_lines) == len(linux_lines)
    ours = np.loadtxt(windows_csv, delimiter=",", skiprows=1, ndmin=2)
    theirs = np.loadtxt(linux_csv, delimiter=",", skiprows=1, ndmin=2)
    assert np.array_equal(ours[:, 0], theirs[:, 0]), "the time columns differ"
    if diverged:
        assert np.all(np.isfinite(ours[-1])) and np.all(np.isfinite(theirs[-1]))
        ours, theirs = ours[:-1], theirs[:-1]
    spacing = np.spacing(np.maximum(np.abs(ours), np.abs(theirs)))
    ulps = np.abs(ours - theirs) / spacing
    assert np.all(ulps <= ULPS), f"{np.count_nonzero(ulps > ULPS)} values differ by more than {ULPS} ulp"


def test_a_panic_inside_the_win64_dll_is_caught_under_wine(unpacked_closed_loop, windows_bin, wine, tmp_path):
    """The panic guard at the C boundary needs unwinding to work on Windows: a test-only build of
    the DLL (cargo feature panic-probe, never exported) panics inside the guard."""
    folder, guid = unpacked_closed_loop
    build = subprocess.run(["bash", REPO_ROOT / "scripts" / "build-fmu-library.sh", "win64-panic-probe"],
                           capture_output=True, text=True, timeout=1800)
    assert build.returncode == 0, build.stderr
    probe = tmp_path / "InvertedPendulumLqr.dll"
    shutil.copy(build.stdout.strip().splitlines()[-1], probe)
    run = wine(windows_bin / "fmi_master.exe", windows_path(probe), guid,
               "file:///" + windows_path(folder / "resources").replace("\\", "/"), "--panic")
    # fmi2Error (3), the panic's message through the logger, the instance refusing further steps.
    assert run.stdout.strip() == "panic status=3 logged=yes do_step_after=3", run.stdout + run.stderr
    with zipfile.ZipFile(fmu_path("InvertedPendulumLqr")) as z:
        shipped = z.read("binaries/win64/InvertedPendulumLqr.dll")
    assert b"pendulumTestPanic" not in shipped


def test_a_win64_only_export_is_refused_by_the_linux_master_naming_the_platforms_it_has(tmp_path):
    assert NATIVE_MASTER.is_file(), f"{NATIVE_MASTER} is missing: cargo build --release"
    export = subprocess.run([NATIVE_MASTER, "export", "--platform", "win64", "--out", tmp_path],
                            capture_output=True, text=True, timeout=1800)
    assert export.returncode == 0, export.stderr
    assert "no FMI cross-check files written" in export.stderr
    with zipfile.ZipFile(tmp_path / "LqrController.fmu") as z:
        assert not [n for n in z.namelist() if n.startswith("binaries/linux64")]
    run = subprocess.run([NATIVE_MASTER, "simulate", tmp_path / "LqrController.fmu"], capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 1
    assert ("has no binary for this platform (linux64): binaries/linux64/LqrController.so is missing "
            "(platforms in the FMU: win64)") in run.stderr, run.stderr
