"""The win64 binary of every FMU, run where it will run: under wine (Debian's wine64).

(a) tests/windows/fmi_master.c, one C master built twice (mingw-w64 for win64, gcc for linux64),
    runs example 4, figure 8 (fmi2Discard) and a hostile subset on the DLL under wine and on the
    .so natively: the outputs (every double as its 64 bits) must be equal.
    Also a sweep of 25 start angles over the whole circle.
(b) The project's own master cross-compiled as pendulum-fmu.exe runs every .fmu and the .ssp
    under wine: its CSVs and exit status must equal the linux64 master's, bit for bit (the
    physics' sin/cos/pow/hypot are the libm crate's on both platforms, src/physics/math.rs).
(c) pendulum-fmu.exe on an FMU that is not ours (tools/tests/foreign/Counter.c, built for both
    platforms): its logger shim (tools/src/master/logger.c, built by mingw-w64) formats the
    FMU's printf-style messages as the linux64 master does.

(d) FMI 3.0 (issue 13 items 4 and 5): the same DLL under binaries/x86_64-windows of every
    target/fmu/fmi3/<Model>.fmu (the export above writes them, nothing is exported again) exports
    every function of fmi3Functions.h; pendulum-fmu.exe runs each FMI 3.0 FMU, figure 8 and a
    system of an FMI 2.0 and an FMI 3.0 FMU with the linux64 master's CSV text, and the foreign
    FMI 3.0 Counter3 (tools/tests/foreign/Counter3.c, built here for both platforms) with its CSV
    and its messages.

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

import pytest

from fmu_helpers import FMI3_FOLDER, MODELS, REPO_ROOT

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


def wineserver_binary(wine):
    for candidate in (Path(wine).with_name("wineserver"), shutil.which("wineserver")):
        if candidate and Path(candidate).is_file():
            return candidate
    pytest.fail(f"wineserver is missing beside {wine} (Debian's wine64 ships it)", pytrace=False)


@pytest.fixture(scope="session")
def wine(tmp_path_factory):
    """A function running a Windows executable under wine in a fresh prefix (argv as given).
    One persistent wineserver serves every run of the session: otherwise it exits 3 s after each
    run and the next run starts it and wine's services again (about 2 s each time; 0.3 s a run
    with them kept). The prefix is booted first with no pipes: the services it starts live as long
    as the server and would otherwise hold a run's captured stdout open (the run never ends)."""
    binary = wine_binary()
    env = dict(os.environ, WINEPREFIX=str(tmp_path_factory.mktemp("wineprefix")), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")
    server = wineserver_binary(binary)
    quiet = dict(env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    subprocess.run([server, "--persistent"], check=True, timeout=60, **quiet)
    subprocess.run([binary, "wineboot", "--init"], check=True, timeout=300, **quiet)

    def run(exe, *args, check=True):
        done = subprocess.run([binary, str(exe), *map(str, args)], capture_output=True, text=True,
                              env=env, timeout=300)
        if check:
            assert done.returncode == 0, f"{exe} {args} under wine: exit {done.returncode}\n{done.stderr}"
        return done

    yield run
    subprocess.run([server, "--kill"], env=env, timeout=60)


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


# The platform folders each standard names: (Linux, Windows).
PLATFORMS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}


def fmu_path(model, standard=2):
    path = (FMU_DIR if standard == 2 else FMU_DIR / FMI3_FOLDER) / f"{model}.fmu"
    assert path.is_file(), f"{path} is missing: run `cargo run --release -- export --platform linux64 --platform win64`"
    return path


def header_functions():
    """The names `FMI3_Export <Type> <name>;` of the official fmi3Functions.h (vendored with Counter3)."""
    text = (FOREIGN / "fmi3" / "fmi3Functions.h").read_text()
    names = set(re.findall(r"^\s*FMI3_Export\s+\w+\s+(fmi3\w+)\s*;", text, re.MULTILINE))
    assert len(names) > 70, sorted(names)
    return names


@pytest.fixture(scope="session")
def unpacked_closed_loop(tmp_path_factory):
    folder = tmp_path_factory.mktemp("InvertedPendulumLqr")
    with zipfile.ZipFile(fmu_path("InvertedPendulumLqr")) as z:
        z.extractall(folder)
    guid = re.search(r'guid="([^"]+)"', (folder / "modelDescription.xml").read_text()).group(1)
    return folder, guid


@pytest.mark.parametrize("standard", PLATFORMS)
@pytest.mark.parametrize("model", MODELS)
def test_every_fmu_carries_linux64_and_win64_and_never_the_shim(model, standard):
    linux, windows = PLATFORMS[standard]
    with zipfile.ZipFile(fmu_path(model, standard)) as z:
        names = set(z.namelist())
    assert f"binaries/{linux}/{model}.so" in names
    assert f"binaries/{windows}/{model}.dll" in names
    assert sum(n.endswith("modelDescription.xml") for n in names) == 1
    assert not [n for n in names if "bcryptprimitives" in n.lower()], names
    assert "documentation/licenses/mingw-w64-runtime.txt" in names


@pytest.mark.parametrize("model", MODELS)
def test_the_fmi3_fmu_carries_the_same_dll_as_the_fmi2_one(model):
    """One binary, both standards: what runs under wine for FMI 3.0 is the FMI 2.0 FMU's DLL."""
    with zipfile.ZipFile(fmu_path(model)) as fmi2, zipfile.ZipFile(fmu_path(model, 3)) as fmi3:
        assert fmi3.read(f"binaries/x86_64-windows/{model}.dll") == fmi2.read(f"binaries/win64/{model}.dll")


@pytest.mark.parametrize("standard", PLATFORMS)
@pytest.mark.parametrize("model", MODELS)
def test_win64_dll_exports_the_fmi_functions_and_imports_system_dlls_only(model, standard, tmp_path):
    with zipfile.ZipFile(fmu_path(model, standard)) as z:
        dll = Path(z.extract(f"binaries/{PLATFORMS[standard][1]}/{model}.dll", tmp_path))
    dump = subprocess.run([tool("x86_64-w64-mingw32-objdump"), "-p", dll], check=True, capture_output=True,
                          text=True).stdout
    assert "file format pei-x86-64" in dump
    imports = {name.lower() for name in re.findall(r"DLL Name: (\S+)", dump)}
    assert imports and imports <= SYSTEM_DLLS, f"non-system imports: {imports - SYSTEM_DLLS}"
    exports = set(re.findall(r"\]\s+(fmi2\w+)$", dump, re.MULTILINE))
    assert len(exports) == 44, sorted(exports)
    # One binary, both standards: every function of fmi3Functions.h, and no other fmi3 name.
    assert set(re.findall(r"\]\s+(fmi3\w+)$", dump, re.MULTILINE)) == header_functions()
    # No inexact maths from the C runtime (src/physics/math.rs; the exact ceil and floor may come).
    msvcrt = dump.split("DLL Name: msvcrt.dll", 1)[1].split("DLL Name:", 1)[0]
    imported = set(re.findall(r"^\s+[0-9a-f]+\s+\d+\s+(\w+)$", msvcrt, re.MULTILINE))
    assert "memcpy" in imported  # the table was read
    math = {"sin", "cos", "tan", "atan", "atan2", "exp", "log", "log10", "pow", "_hypot", "hypot", "sqrt", "fma"}
    assert not imported & math, sorted(imported & math)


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
    # The sweep of start angles: some balanced, some fallen, every one bit-identical (above).
    sweep = [v for k, v in lines.items() if k.startswith("sweep")]
    assert len(sweep) == 25
    assert any(v.startswith("status=0 ") for v in sweep) and any(v.startswith("status=2 ") for v in sweep), sweep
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


def argv(args, convert):
    """The command-line arguments of `args`, each Path and each (NAME, Path) pair's Path as `convert` writes it."""
    for arg in args:
        if isinstance(arg, tuple):
            yield f"{arg[0]}={convert(arg[1])}"
        else:
            yield convert(arg) if isinstance(arg, Path) else arg


def simulate_on_both(windows_bin, wine, tmp_path, *args):
    """`simulate ARGS --output CSV` by the linux64 master and by pendulum-fmu.exe under wine: the
    linux64 run and CSV text, the win64 run and CSV text. An argument that is a Path, or a
    (NAME, Path) pair for a system's component, is given to wine as a Windows path."""
    assert NATIVE_MASTER.is_file(), f"{NATIVE_MASTER} is missing: cargo build --release"
    linux_csv, windows_csv = tmp_path / "linux64.csv", tmp_path / "win64.csv"
    linux = subprocess.run([NATIVE_MASTER, "simulate", *argv(args, str), "--output", linux_csv],
                           capture_output=True, text=True, timeout=300)
    windows = wine(windows_bin / "pendulum-fmu.exe", "simulate", *argv(args, windows_path),
                   "--output", windows_path(windows_csv), check=False)
    return linux, text_of(linux_csv), windows, text_of(windows_csv)


def text_of(path):
    return path.read_text() if path.is_file() else None


def assert_same_csv(runs, status, rows=100):
    linux, linux_csv, windows, windows_csv = runs
    assert linux.returncode == status, linux.stderr
    assert windows.returncode == status, windows.stdout + windows.stderr
    assert len(linux_csv.splitlines()) > rows
    # Bit for bit, figure 8's diverged last row (|theta| ~ 1e152) included: the physics' sin/cos
    # are the libm crate's on both platforms (src/physics/math.rs), not the C runtimes'.
    assert windows_csv == linux_csv


@pytest.mark.parametrize("case", [*SIMULATIONS, "ssp"])
def test_simulate_exe_under_wine_writes_the_csv_of_the_linux64_master(case, windows_bin, wine, tmp_path):
    if case == "ssp":
        source, extra = FMU_DIR / "InvertedPendulumLqr.ssp", []
    else:
        source, extra = fmu_path("InvertedPendulumLqr" if case == "figure8" else case), SIMULATIONS[case]
    assert source.is_file(), source
    runs = simulate_on_both(windows_bin, wine, tmp_path, source, *extra)
    assert_same_csv(runs, 1 if case == "figure8" else 0)


# The FMI 3.0 FMUs: every model (the swing-up's events and Integer mode included) from a start
# that moves it, and figure 8 (fmi3DoStep's terminateSimulation: exit 1, the CSV up to the last
# finite time).
FMI3_SIMULATIONS = {
    **{model: SIMULATIONS.get(model, []) for model in MODELS},
    "figure8": SIMULATIONS["figure8"],
}


@pytest.mark.parametrize("case", FMI3_SIMULATIONS)
def test_simulate_exe_under_wine_writes_the_csv_of_the_linux64_master_for_fmi3(case, windows_bin, wine, tmp_path):
    source = fmu_path("InvertedPendulumLqr" if case == "figure8" else case, 3)
    runs = simulate_on_both(windows_bin, wine, tmp_path, source, *FMI3_SIMULATIONS[case])
    assert_same_csv(runs, 1 if case == "figure8" else 0)
    if case == "figure8":
        assert "fmi3DoStep" in runs[2].stderr, runs[2].stderr


def plant_and_controller(plant, controller):
    """The pendulum-lqr system (controller first) of a plant and a controller FMU, from theta = 0.3."""
    wiring = [a for s in ("x", "x_dot", "theta", "theta_dot") for a in ("--connect", f"plant.{s}=controller.{s}")]
    return [("controller", controller), ("plant", plant), *wiring, "--connect", "controller.F=plant.F",
            "--set", "plant.theta=0.3"]


@pytest.mark.parametrize("plant_standard, controller_standard", [(3, 2), (2, 3)])
def test_simulate_exe_under_wine_runs_a_system_of_an_fmi2_and_an_fmi3_fmu_as_linux64(
        plant_standard, controller_standard, windows_bin, wine, tmp_path):
    system = plant_and_controller(fmu_path("InvertedPendulum", plant_standard),
                                  fmu_path("LqrController", controller_standard))
    runs = simulate_on_both(windows_bin, wine, tmp_path, *system)
    assert_same_csv(runs, 0)
    # The same numbers as the system of the two FMI 2.0 FMUs (the linux64 master).
    fmi2 = plant_and_controller(fmu_path("InvertedPendulum"), fmu_path("LqrController"))
    both_fmi2 = subprocess.run([NATIVE_MASTER, "simulate", *argv(fmi2, str)], capture_output=True, text=True,
                               timeout=300)
    assert both_fmi2.returncode == 0, both_fmi2.stderr
    assert both_fmi2.stdout == runs[1]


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


@pytest.mark.parametrize("foreign, settings, message", [
    # %d %s %g %.2f %zu %lld and a literal %: C99 formats, which msvcrt's own vsnprintf lacks.
    ("counter_fmu", ["fail_at=3"], "step 3 of Counter failed at t = 0.5 (k = 2.00, 100%, 64 bytes, 1099511627776)"),
    # Longer than the shim's first buffer (512 bytes): formatted again into one of its length.
    ("counter_fmu", ["fail_at=2", "fatal=true"], "step 2 is fatal:" + " " * 3000 + " end"),
    # FMI 3.0: the logger takes the message the FMU formatted (not variadic, no shim).
    ("counter3_fmu", ["fail_at=3"], "step 3 of Counter3 failed at t = 0.5 (k = 2.00)"),
])
def test_simulate_exe_formats_a_foreign_fmus_messages_as_the_linux64_master(
        foreign, settings, message, request, windows_bin, wine):
    fmu = request.getfixturevalue(foreign)
    args = [arg for setting in settings for arg in ("--set", setting)]
    linux = subprocess.run([NATIVE_MASTER, "simulate", fmu, *args], capture_output=True, text=True,
                           timeout=60)
    windows = wine(windows_bin / "pendulum-fmu.exe", "simulate", windows_path(fmu), *args, check=False)
    assert linux.returncode == windows.returncode == 1, windows.stderr
    assert message in linux.stderr, linux.stderr
    assert message in windows.stderr, windows.stderr


@pytest.fixture(scope="session")
def counter3_fmu(tmp_path_factory):
    """The foreign FMI 3.0 Counter3 (compiled as tools/tests/master_foreign3.rs does, against the
    vendored official headers, warnings as errors) with an x86_64-linux and an x86_64-windows binary."""
    folder = tmp_path_factory.mktemp("counter3")
    so, dll, fmu = folder / "Counter3.so", folder / "Counter3.dll", folder / "Counter3.fmu"
    flags = ["-shared", "-O1", "-std=c99", "-Wall", "-Werror", f"-I{FOREIGN / 'fmi3'}"]
    subprocess.run(["gcc", *flags, "-fPIC", "-o", so, FOREIGN / "Counter3.c"], check=True)
    subprocess.run([tool("x86_64-w64-mingw32-gcc"), *flags, "-o", dll, FOREIGN / "Counter3.c"], check=True)
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(FOREIGN / "modelDescription3.xml", "modelDescription.xml")
        z.write(so, "binaries/x86_64-linux/Counter3.so")
        z.write(dll, "binaries/x86_64-windows/Counter3.dll")
    return fmu


@pytest.mark.parametrize("case", ["alone", "terminated", "with_counter"])
def test_simulate_exe_runs_a_foreign_fmi3_fmu_as_the_linux64_master(case, counter3_fmu, counter_fmu, windows_bin,
                                                                     wine, tmp_path):
    args = {
        "alone": [counter3_fmu, "--set", "k=3", "--set", "u=2", "--set", "offset=2"],
        # terminateSimulation with fmi3Discard: exit 1, the CSV up to the last successful time.
        "terminated": [counter3_fmu, "--set", "stop_at=0.625"],
        # The FMI 2.0 Counter and Counter3, a connection each way (master_foreign3.rs's system).
        "with_counter": [("counter", counter_fmu), ("counter3", counter3_fmu), "--connect", "counter.y=counter3.u",
                         "--connect", "counter3.n=counter.increment"],
    }[case]
    runs = simulate_on_both(windows_bin, wine, tmp_path, *args)
    assert_same_csv(runs, 1 if case == "terminated" else 0, rows=3)
    if case == "alone":
        assert runs[1].splitlines()[2] == "0.25,0.75,0.5,1,3,0"
    if case == "terminated":
        assert "the FMU terminated the simulation at t = 0.625" in runs[2].stderr, runs[2].stderr


@pytest.mark.parametrize("flag, probe_name", [("--panic", "panic"), ("--panic3", "panic3")])
def test_a_panic_inside_the_win64_dll_is_caught_under_wine(flag, probe_name, unpacked_closed_loop, windows_bin, wine,
                                                           tmp_path):
    """The panic guard at the C boundary needs unwinding to work on Windows: a test-only build of
    the DLL (cargo feature panic-probe, never exported) panics inside the guard, FMI 2.0's
    (pendulumTestPanic) and FMI 3.0's (pendulumTestPanic3; the FMI 3.0 FMU ships the same DLL)."""
    folder, guid = unpacked_closed_loop
    build = subprocess.run(["bash", REPO_ROOT / "scripts" / "build-fmu-library.sh", "win64-panic-probe"],
                           capture_output=True, text=True, timeout=1800)
    assert build.returncode == 0, build.stderr
    probe = tmp_path / "InvertedPendulumLqr.dll"
    shutil.copy(build.stdout.strip().splitlines()[-1], probe)
    run = wine(windows_bin / "fmi_master.exe", windows_path(probe), guid,
               "file:///" + windows_path(folder / "resources").replace("\\", "/"), flag)
    # fmi2Error / fmi3Error (3), the panic's message through the logger, the instance refusing
    # further steps.
    assert run.stdout.strip() == f"{probe_name} status=3 logged=yes do_step_after=3", run.stdout + run.stderr
    for standard, (_, windows) in PLATFORMS.items():
        with zipfile.ZipFile(fmu_path("InvertedPendulumLqr", standard)) as z:
            shipped = z.read(f"binaries/{windows}/InvertedPendulumLqr.dll")
        assert b"pendulumTestPanic" not in shipped, standard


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
    # The FMI 3.0 FMU of the same export, in FMI 3.0's platform names.
    run = subprocess.run([NATIVE_MASTER, "simulate", tmp_path / FMI3_FOLDER / "LqrController.fmu"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    assert ("has no binary for this platform (x86_64-linux): binaries/x86_64-linux/LqrController.so is missing "
            "(platforms in the FMU: x86_64-windows)") in run.stderr, run.stderr


def test_a_linux64_only_export_is_refused_by_the_win64_master_under_wine_naming_the_platforms_it_has(
        windows_bin, wine, tmp_path):
    assert NATIVE_MASTER.is_file(), f"{NATIVE_MASTER} is missing: cargo build --release"
    export = subprocess.run([NATIVE_MASTER, "export", "--out", tmp_path], capture_output=True, text=True,
                            timeout=1800)
    assert export.returncode == 0, export.stderr
    with zipfile.ZipFile(tmp_path / "LqrController.fmu") as z:
        assert not [n for n in z.namelist() if n.startswith("binaries/win64")]
    run = wine(windows_bin / "pendulum-fmu.exe", "simulate", windows_path(tmp_path / "LqrController.fmu"),
               check=False)
    assert run.returncode == 1, run.stdout + run.stderr
    assert ("has no binary for this platform (win64): binaries/win64/LqrController.dll is missing "
            "(platforms in the FMU: linux64)") in run.stderr, run.stderr
    run = wine(windows_bin / "pendulum-fmu.exe", "simulate",
               windows_path(tmp_path / FMI3_FOLDER / "LqrController.fmu"), check=False)
    assert run.returncode == 1, run.stdout + run.stderr
    assert ("has no binary for this platform (x86_64-windows): binaries/x86_64-windows/LqrController.dll is "
            "missing (platforms in the FMU: x86_64-linux)") in run.stderr, run.stderr
