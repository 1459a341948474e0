"""The aarch64-linux binaries (FMI 3.0's platform name; FMI 2.0 has none, so the FMI 2.0 FMUs do not
carry them), run where they would run: under Debian's qemu-user (qemu-aarch64 -L <aarch64 glibc>).

`scripts/build-fmu-library.sh aarch64-linux` builds the FMU library with Debian's rustc-web (std
from source) linked by zig for glibc 2.17; `aarch64-linux-cli` builds the pendulum-fmu CLI the
same way. Checked here:
- the library is an aarch64 ELF shared object needing no glibc symbol version above 2.17, and
  nothing from libm (the physics' maths is the libm crate's, src/physics/math.rs);
- the physics gives the x86-64 result bit for bit: examples/fmi2_cs_trajectory.c, built for
  x86-64 (gcc) and for aarch64 (zig cc), prints whole trajectories as hex floats through the FMI
  2.0 ABI of the linux64 library (natively) and of the aarch64 library (under qemu); the texts must
  be equal. tests/windows/fmi_master.c (example 4, figure 8, a sweep of 25 start angles, hostile
  calls) gives the same output on both too, and a panic inside the FMI guard is caught (a
  test-only build, `aarch64-linux-panic-probe`);
- the aarch64 CLI runs under qemu: it draws a sweep map with the same bytes as the x86-64 CLI,
  and refuses an FMU without a binary for its platform, naming the platforms the FMU has.

- the FMI 3.0 FMUs carry the library `scripts/build-fmu-library.sh aarch64-linux` prints as
  binaries/aarch64-linux/<modelIdentifier>.so (tests/run.sh exports with --platform
  aarch64-linux); the aarch64 CLI, whose FMI 3.0 import picks binaries/aarch64-linux/, runs
  `simulate` under qemu on them: example 4 (target/fmu/fmi3/InvertedPendulumLqr.fmu --set x=-2
  --set x_dot=2 --set theta=1 --stop-time 10), figure 8 (theta = 1.5: the partial CSV and exit
  1) and the plant + controller system; each CSV is the x86-64 CLI's (x86_64-linux binary) text
  for text. On the FMI 2.0 FMUs (no aarch64 binary: FMI 2.0 has no name for it) the aarch64 CLI
  refuses, naming the FMU's platforms.

tests/run.sh installs qemu-user and the aarch64 glibc (scripts/install-aarch64-toolchain.sh
--with-qemu) before pytest.
"""

import math
import re
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path

import pytest

from fmu_helpers import REPO_ROOT
from test_export_platforms import LIBM_FUNCTIONS, newest_glibc_needed

BUILD = REPO_ROOT / "scripts" / "build-fmu-library.sh"
FMU_DIR = REPO_ROOT / "target" / "fmu"
FMI3_DIR = FMU_DIR / "fmi3"
EXPORT = "cargo run --release -- export --platform linux64 --platform win64 --platform aarch64-linux"
NATIVE_CLI = REPO_ROOT / "target" / "release" / "pendulum-fmu"
TRAJECTORY_C = REPO_ROOT / "examples" / "fmi2_cs_trajectory.c"
C_MASTER = REPO_ROOT / "tests" / "windows" / "fmi_master.c"
SYSROOT = Path("/usr/aarch64-linux-gnu")  # Debian's libc6-arm64-cross
INSTALL = "scripts/install-aarch64-toolchain.sh --with-qemu"
EM_AARCH64 = 183


def built(what):
    """Runs scripts/build-fmu-library.sh WHAT and returns the path on its last stdout line."""
    run = subprocess.run(["bash", BUILD, what], capture_output=True, text=True, timeout=1800)
    assert run.returncode == 0, f"build-fmu-library.sh {what} failed:\n{run.stderr}"
    path = Path(run.stdout.strip().splitlines()[-1])
    assert path.is_file(), f"build-fmu-library.sh {what} printed {path}, which is missing"
    return path


def test_without_rustc_web_the_build_names_the_install_script(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "PENDULUM_FMU_CACHE": str(tmp_path / "cache")}
    run = subprocess.run(["bash", BUILD, "aarch64-linux"], capture_output=True, text=True, env=env,
                         timeout=300)
    assert run.returncode == 1
    assert "error: the aarch64-linux build needs Debian's rustc-web" in run.stderr, run.stderr
    assert "scripts/install-aarch64-toolchain.sh" in run.stderr, run.stderr
    assert run.stdout == ""


@pytest.fixture(scope="session")
def aarch64_library():
    return built("aarch64-linux")


@pytest.fixture(scope="session")
def aarch64_cli():
    return built("aarch64-linux-cli")


@pytest.fixture(scope="session")
def qemu():
    """A function running an aarch64 program under qemu-aarch64 with Debian's aarch64 glibc."""
    binary = shutil.which("qemu-aarch64")
    if not binary:
        pytest.fail(f"qemu-aarch64 is missing: run {INSTALL} (tests/run.sh does it)", pytrace=False)
    if not (SYSROOT / "lib" / "ld-linux-aarch64.so.1").is_file():
        pytest.fail(f"the aarch64 glibc is missing from {SYSROOT}: run {INSTALL}", pytrace=False)

    def run(*argv, **kwargs):
        return subprocess.run([binary, "-L", str(SYSROOT), *map(str, argv)], capture_output=True,
                              text=True, timeout=600, **kwargs)

    return run


@pytest.fixture(scope="session")
def c_programs(tmp_path_factory):
    """The C drivers built for x86-64 (gcc) and for aarch64 (zig cc, glibc 2.17):
    {name: (x86_64 executable, aarch64 executable)}."""
    folder = tmp_path_factory.mktemp("c-programs")
    zig = built("zig")
    programs = {}
    for source in (TRAJECTORY_C, C_MASTER):
        native, arm = folder / f"{source.stem}-x86_64", folder / f"{source.stem}-aarch64"
        subprocess.run(["gcc", "-O2", "-Wall", "-Werror", "-o", native, source, "-ldl", "-lm"], check=True)
        # -ffp-contract=off: clang fuses a*b+c on aarch64 by default (gcc on x86-64 cannot), which
        # would change the drivers' own inputs; the FMU's Rust code is never contracted.
        subprocess.run([zig, "cc", "-target", "aarch64-linux-gnu.2.17", "-O2", "-ffp-contract=off",
                        "-Wall", "-Werror", "-o", arm, source, "-ldl", "-lm"], check=True)
        programs[source.stem] = (native, arm)
    return programs


def unpacked(model, folder):
    """The linux64 library, GUID and resource URI of the exported FMI 2.0 FMU."""
    fmu = FMU_DIR / f"{model}.fmu"
    assert fmu.is_file(), f"{fmu} is missing: run `cargo run --release -- export`"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    guid = re.search(r'guid="([^"]+)"', (folder / "modelDescription.xml").read_text()).group(1)
    return folder / "binaries" / "linux64" / f"{model}.so", guid, (folder / "resources").as_uri()


# ------------------------------------------------------------------ the binaries themselves

def elf_header(path):
    """(class, byte order, type, machine) from the ELF header, read here with struct."""
    head = path.read_bytes()[:20]
    assert head[:4] == b"\x7fELF", f"{path} is not an ELF file"
    byte_order = "<" if head[5] == 1 else ">"
    e_type, e_machine = struct.unpack(byte_order + "HH", head[16:20])
    return head[4], head[5], e_type, e_machine


def test_the_library_is_an_aarch64_elf_shared_object(aarch64_library):
    # ELFCLASS64, little-endian, ET_DYN, EM_AARCH64
    assert elf_header(aarch64_library) == (2, 1, 3, EM_AARCH64)
    header = subprocess.run(["readelf", "-h", aarch64_library], check=True, capture_output=True,
                            text=True).stdout
    assert re.search(r"Machine:\s+AArch64", header), header


def test_the_cli_is_an_aarch64_elf_executable(aarch64_cli):
    cls, order, e_type, machine = elf_header(aarch64_cli)
    assert (cls, order, machine) == (2, 1, EM_AARCH64)
    assert e_type in (2, 3)  # ET_EXEC or a position-independent ET_DYN


def dynamic_needs(path):
    dump = subprocess.run(["objdump", "-p", path], check=True, capture_output=True, text=True).stdout
    return set(re.findall(r"NEEDED\s+(\S+)", dump))


@pytest.mark.parametrize("which", ["aarch64_library", "aarch64_cli"])
def test_no_glibc_symbol_version_above_2_17(which, request):
    binary = request.getfixturevalue(which)
    assert newest_glibc_needed(binary) <= (2, 17)
    # zig links its unwinder in: nothing beyond glibc itself (no libgcc_s) is needed at run time.
    assert dynamic_needs(binary) <= {"libc.so.6", "libpthread.so.0", "libdl.so.2", "libm.so.6",
                                     "ld-linux-aarch64.so.1"}


def test_the_library_needs_nothing_from_libm(aarch64_library):
    dynamic = subprocess.run(["objdump", "-T", aarch64_library], check=True, capture_output=True,
                             text=True).stdout
    undefined = {line.split()[-1] for line in dynamic.splitlines() if "*UND*" in line}
    assert "malloc" in undefined  # the table was read
    assert not undefined & LIBM_FUNCTIONS, sorted(undefined & LIBM_FUNCTIONS)
    assert not any(n.startswith("libm.so") for n in dynamic_needs(aarch64_library))
    exported = {line.split()[-1] for line in dynamic.splitlines() if " .text" in line}
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetReal"} <= exported


# ------------------------------------------------------------------ the physics under qemu

def wrapped(angle):
    return math.remainder(angle, 2 * math.pi)


def example4_settles(rows):
    x, theta = rows[-1][1], rows[-1][3]
    assert len(rows) == 1001 and abs(x) < 1e-3 and abs(theta) < 1e-3, rows[-1]


def figure8_stops(rows, tail):
    assert re.fullmatch(r"status 2 at step \d+", tail), tail  # fmi2Discard: the run diverged


def swing_up_catches(rows):
    x, theta = rows[-1][1], rows[-1][3]
    assert len(rows) == 2001 and abs(x) < 0.01 and abs(wrapped(theta)) < 0.01, rows[-1]
    assert abs(wrapped(rows[0][3])) > 3  # it started hanging


# (model, stop time, start values VR=VALUE, printed VRs, what the x86-64 run must show:
# docs/model.md's outcome, so that equal texts are not equal failures)
CASES = {
    "example4": ("InvertedPendulumLqr", 10, ["18=-2", "19=2", "20=1"], [18, 19, 20, 21, 22, 23],
                 lambda rows, tail: example4_settles(rows)),
    # The paper's finite-horizon gain (the Riccati sweep backwards in time, then K(t) on each step).
    "example4_finite_horizon": ("InvertedPendulumLqr", 10, ["18=-2", "19=2", "20=1", "13=10"],
                                [18, 19, 20, 21, 22, 26], lambda rows, tail: example4_settles(rows)),
    "figure8": ("InvertedPendulumLqr", 10, ["20=1.5"], [18, 19, 20, 21, 22], figure8_stops),
    # From hanging (the default start): energy pumping, the catch, the LQR (sin, cos, events).
    "swing_up": ("InvertedPendulumSwingUp", 20, [], [22, 23, 24, 25, 26, 27, 28],
                 lambda rows, tail: swing_up_catches(rows)),
}


def parsed(csv_text):
    lines = csv_text.strip().splitlines()
    tail = lines[-1] if lines[-1].startswith("status") else ""
    rows = [[float.fromhex(v) for v in line.split(",")] for line in lines if not line.startswith("status")]
    return rows, tail


@pytest.mark.parametrize("case", CASES)
def test_the_trajectory_under_qemu_is_the_x86_64_one_bit_for_bit(case, aarch64_library, c_programs,
                                                                  qemu, tmp_path):
    model, stop, starts, printed, outcome = CASES[case]
    linux64_library, guid, resources = unpacked(model, tmp_path)
    native, arm = c_programs["fmi2_cs_trajectory"]
    args = [guid, resources, str(stop), "0.01", *starts, "--", *map(str, printed)]
    x86 = subprocess.run([native, linux64_library, *args], capture_output=True, text=True, timeout=300)
    assert x86.returncode == 0, x86.stderr
    outcome(*parsed(x86.stdout))
    aarch64 = qemu(arm, aarch64_library, *args)
    assert aarch64.returncode == 0, aarch64.stderr
    assert aarch64.stdout == x86.stdout


def test_the_c_master_gives_the_same_output_under_qemu(aarch64_library, c_programs, qemu, tmp_path):
    linux64_library, guid, resources = unpacked("InvertedPendulumLqr", tmp_path)
    native, arm = c_programs["fmi_master"]
    x86 = subprocess.run([native, linux64_library, guid, resources], capture_output=True, text=True,
                         timeout=300)
    assert x86.returncode == 0, x86.stderr
    assert x86.stdout.startswith("example4 status=0 steps=1000 ")
    assert "hostile messages_logged=yes" in x86.stdout
    aarch64 = qemu(arm, aarch64_library, guid, resources)
    assert aarch64.returncode == 0, aarch64.stderr
    assert aarch64.stdout == x86.stdout


@pytest.mark.parametrize("flag, probe_name", [("--panic", "panic"), ("--panic3", "panic3")])
def test_a_panic_inside_the_aarch64_library_is_caught_under_qemu(flag, probe_name, c_programs, qemu, tmp_path):
    """The panic guard at the C boundary needs unwinding on aarch64 too (std from source with
    panic_unwind, zig's unwinder): a test-only build (cargo feature panic-probe, never shipped)
    panics inside the guard, FMI 2.0's and FMI 3.0's; the importer's process must live on."""
    probe = built("aarch64-linux-panic-probe")
    _, guid, resources = unpacked("InvertedPendulumLqr", tmp_path)
    _, arm = c_programs["fmi_master"]
    run = qemu(arm, probe, guid, resources, flag)
    assert run.returncode == 0, run.stderr
    # fmi2Error / fmi3Error (3), the panic's message through the logger, the instance refusing
    # further steps.
    assert run.stdout.strip() == f"{probe_name} status=3 logged=yes do_step_after=3", run.stdout + run.stderr


# ------------------------------------------------------------------ the CLI under qemu

def test_the_aarch64_cli_draws_the_sweep_map_the_x86_64_cli_draws(aarch64_cli, qemu, tmp_path):
    assert NATIVE_CLI.is_file(), f"{NATIVE_CLI} is missing: cargo build --release"
    runs = tmp_path / "roa.csv"
    sweep = subprocess.run([NATIVE_CLI, "sweep", "--preset", "roa", "--grid", "5", "--fmu-dir", FMU_DIR,
                            "--output", runs], capture_output=True, text=True, timeout=300)
    assert sweep.returncode == 0, sweep.stderr
    x86_map, aarch64_map = tmp_path / "x86_64.svg", tmp_path / "aarch64.svg"
    draw = ["sweep", "--preset", "roa", "--from-csv", runs, "--map"]
    x86 = subprocess.run([NATIVE_CLI, *draw, x86_map], capture_output=True, text=True, timeout=300)
    assert x86.returncode == 0, x86.stderr
    aarch64 = qemu(aarch64_cli, *draw, aarch64_map)
    assert aarch64.returncode == 0, aarch64.stderr
    assert b"<svg" in aarch64_map.read_bytes()[:200]
    assert aarch64_map.read_bytes() == x86_map.read_bytes()


def test_the_aarch64_cli_refuses_an_fmu_without_its_platform(aarch64_cli, qemu, tmp_path):
    # The FMI 2.0 FMUs carry linux64 and win64 only (FMI 2.0 names no aarch64 platform).
    version = qemu(aarch64_cli, "--version")
    assert version.returncode == 0, version.stderr
    native_version = subprocess.run([NATIVE_CLI, "--version"], capture_output=True, text=True, check=True)
    assert version.stdout == native_version.stdout
    fmu = FMU_DIR / "InvertedPendulumLqr.fmu"
    with zipfile.ZipFile(fmu) as z:
        platforms = sorted({n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") == 2})
    run = qemu(aarch64_cli, "simulate", fmu, "--stop-time", "1", "--output", tmp_path / "out.csv")
    assert run.returncode == 1
    assert run.stderr.startswith("error: "), run.stderr
    assert "has no binary for this platform" in run.stderr, run.stderr
    assert f"(platforms in the FMU: {', '.join(platforms)})" in run.stderr, run.stderr
    assert not (tmp_path / "out.csv").exists()


def settled(csv_text, x="x", theta="theta"):
    header, *rows = csv_text.strip().splitlines()
    names = [n.strip('"') for n in header.split(",")]
    last = dict(zip(names, map(float, rows[-1].split(","))))
    return len(rows) == 1001 and last["time"] == 10 and abs(last[x]) < 1e-3 and abs(last[theta]) < 1e-3


def fmi3(model):
    return FMI3_DIR / f"{model}.fmu"


SYSTEM = [f"controller={fmi3('LqrController')}", f"plant={fmi3('InvertedPendulum')}",
          *[a for s in ("x", "x_dot", "theta", "theta_dot") for a in ("--connect", f"plant.{s}=controller.{s}")],
          "--connect", "controller.F=plant.F"]

# (simulate's arguments, its exit status, what the x86-64 CSV must show: docs/model.md's outcome,
# so that equal texts are not equal failures)
SIMULATIONS = {
    "example4": ([fmi3("InvertedPendulumLqr"), "--set", "x=-2", "--set", "x_dot=2", "--set", "theta=1",
                  "--stop-time", "10"], 0, settled),
    # The motion diverges: the FMU ends the run at t = 2.524, the CSV holds the rows up to there.
    "figure8": ([fmi3("InvertedPendulumLqr"), "--set", "theta=1.5", "--stop-time", "10"], 1,
                lambda text: text.splitlines()[-1].startswith("2.524,")),
    "plant_and_controller": ([*SYSTEM, "--set", "plant.x=-2", "--set", "plant.x_dot=2", "--set", "plant.theta=1",
                              "--stop-time", "10"], 0, lambda text: settled(text, "plant.x", "plant.theta")),
}


@pytest.mark.parametrize("case", SIMULATIONS)
def test_the_aarch64_cli_simulates_the_fmi3_fmus_aarch64_binaries_with_the_x86_64_csv(
        case, aarch64_cli, qemu, tmp_path):
    """Issue 13's final test: the cross-compiled master runs example 4 under qemu with the x86-64
    result, the FMUs' aarch64-linux binaries doing the physics."""
    args, status, outcome = SIMULATIONS[case]
    for fmu in {a for a in map(str, args) if a.endswith(".fmu")}:
        path = Path(fmu.split("=")[-1])
        assert path.is_file(), f"{path} is missing: run `{EXPORT}`"
        with zipfile.ZipFile(path) as z:
            assert f"binaries/aarch64-linux/{path.stem}.so" in z.namelist(), f"{path}: run `{EXPORT}`"
            carried = Path(z.extract(f"binaries/aarch64-linux/{path.stem}.so", tmp_path / path.stem))
        assert elf_header(carried) == (2, 1, 3, EM_AARCH64)
    x86_csv, arm_csv = tmp_path / "x86_64.csv", tmp_path / "aarch64.csv"
    x86 = subprocess.run([NATIVE_CLI, "simulate", *args, "--output", x86_csv], capture_output=True, text=True,
                         timeout=300)
    assert x86.returncode == status, x86.stderr
    assert outcome(x86_csv.read_text()), x86_csv.read_text()[-500:]
    arm = qemu(aarch64_cli, "simulate", *args, "--output", arm_csv)
    assert arm.returncode == status, arm.stderr
    assert arm_csv.read_text() == x86_csv.read_text()
    # The same error, but for the path of the result.
    assert arm.stderr.replace(str(arm_csv), "OUT") == x86.stderr.replace(str(x86_csv), "OUT")
