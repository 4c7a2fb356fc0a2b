"""The C export on two non-x86 CPUs, under QEMU: the example program cross-compiled for
aarch64 Linux (static, run by qemu-aarch64) and the bare-metal Cortex-M7 firmware of
`uuv-casadi codegen` (run by qemu-system-arm on the mps2-an500 board). Every output of
every record must equal the independent host build's to 1e-9 relative. Both are built by
the commands of the export's README, run as written: what users are told to type is what
CI runs."""

from __future__ import annotations

import math
import os
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest

from uuv_casadi.codegen.compiler import CodegenError, find_compiler
from uuv_casadi.codegen.example import example_outputs
from uuv_casadi.codegen.firmware import (
    FirmwarePhase,
    build_firmware,
    firmware_size,
    parse_firmware_output,
    render_records_h,
    run_firmware,
    spread,
    write_firmware,
)
from uuv_casadi.codegen.generate import WorkSizes
from uuv_casadi.formulation.phase import Phase

from .conftest import HEAP_SYMBOLS, image_identifiers

#: |ours - host| <= REL * max(1, |host|), entry by entry.
REL = 1e-9
AARCH64_CC = "aarch64-linux-gnu-gcc"
AARCH64_CFLAGS = "-std=c99 -O2 -Wall -Wextra -Werror"
EM_AARCH64 = (183).to_bytes(2, "little")
PHASES = [phase.value for phase in Phase]


def symbol(phase: str) -> str:
    return f"uuv_{phase}_step"


def need(*tools: str) -> None:
    for tool in tools:
        if shutil.which(tool) is None:
            pytest.skip(f"{tool} not installed")


class Jobs:
    """Commands started at once, each writing to its log; `wait` fails with a log's tail."""

    def __init__(self, jobs: list[tuple[list[str], Path]]) -> None:
        self.jobs, self.procs = jobs, []
        for cmd, log in jobs:
            handle = log.open("w")
            proc = subprocess.Popen(cmd, stdout=handle, stderr=subprocess.STDOUT)
            self.procs.append((proc, handle))

    def wait(self) -> None:
        for (cmd, log), (proc, handle) in zip(self.jobs, self.procs, strict=True):
            proc.wait()
            handle.close()
            assert proc.returncode == 0, (
                f"{' '.join(cmd)}: exit {proc.returncode}\n" + (log.read_text()[-3000:])
            )


def run_all(jobs: list[tuple[list[str], Path]]) -> None:
    """Run commands concurrently, each writing to its log; fail with the log's tail."""
    Jobs(jobs).wait()


@pytest.fixture(scope="module")
def export(paper_export) -> Path:
    """`uuv-casadi codegen` of the paper config, each phase built for this machine, as
    docs/codegen.md does it (`paper_export`, shared with the docs test): its export ships
    DAQP's C sources in OUT/daqp, so it builds for any CPU."""
    assert (paper_export / "daqp" / "src" / "daqp.c").is_file()
    return paper_export


@pytest.fixture(scope="module")
def host(export, tmp_path_factory):
    """Each phase's example built by its own Makefile for this machine (up to date: the
    docs' `make -C export/<phase>` built it)."""
    need("make")
    logs = tmp_path_factory.mktemp("host")
    run_all(
        [
            (["make", "-C", str(export / p), f"CC={find_compiler()}", f"{symbol(p)}_example"],
             logs / f"make-{p}.log")
            for p in PHASES
        ]
    )  # fmt: skip
    return {p: export / p / f"{symbol(p)}_example" for p in PHASES}


def host_outputs(host, phase: str, records: Path) -> list[np.ndarray]:
    outputs = example_outputs(host[phase], records)
    n_records = len(records.read_text().splitlines())
    assert len(outputs) == n_records > 1
    assert all(np.all(np.isfinite(o)) and np.any(o != 0) for o in outputs)
    assert not np.array_equal(outputs[0], outputs[-1])  # the records reach the step
    return outputs


def assert_same(ours: list[np.ndarray], host: list[np.ndarray], what: str) -> None:
    assert len(ours) == len(host), f"{what}: {len(ours)} records, host {len(host)}"
    for k, (a, b) in enumerate(zip(ours, host, strict=True)):
        assert a.shape == b.shape, f"{what} record {k}: {a.shape} values, host {b.shape}"
        ok = (np.abs(a - b) <= REL * np.maximum(1.0, np.abs(b))) | (a == b)
        bad = np.flatnonzero(~ok)[:5]
        assert bad.size == 0, f"{what} record {k}: entries {bad}: {a[bad]} vs host {b[bad]}"


def elf_interpreter(elf: bytes) -> bool:
    """True if a 64-bit little-endian ELF file has a PT_INTERP program header (a dynamic
    loader: it is not statically linked)."""
    (phoff,) = struct.unpack_from("<Q", elf, 0x20)
    phentsize, phnum = struct.unpack_from("<HH", elf, 0x36)
    return any(struct.unpack_from("<I", elf, phoff + i * phentsize)[0] == 3 for i in range(phnum))


def readme_commands(readme: Path) -> list[str]:
    """The shell commands of the export README's build block, in order (comment lines
    dropped)."""
    block = readme.read_text().split("\n## Build\n", 1)[1].split("```sh\n", 1)[1]
    lines = block.split("```", 1)[0].splitlines()
    return [line for line in lines if line.strip() and not line.lstrip().startswith("#")]


def cross_build_example(folder: Path) -> list[str]:
    """The export README's aarch64 command for the phase in `folder`: its Makefile's
    example program, statically linked."""
    return ["make", "-C", str(folder), "example", f"CC={AARCH64_CC}", "LDFLAGS=-static"]


M7_FLAGS = "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb " + AARCH64_CFLAGS


@pytest.fixture(scope="module")
def cross_builds(export, tmp_path_factory):
    """Started at once, before the README's commands (`readme_build`), so they compile on
    the core those one-compiler steps leave idle; each test waits for its own (`Jobs.wait`):
    "aarch64", short's example by the README's aarch64 command in a fresh copy of the export
    (`test_aarch64_linux_equals_host`), and "m7", `make lib` of each phase with the
    Cortex-M7 flags in another (`test_phase_makefiles_build_the_libraries_for_cortex_m7`).
    A build whose tools are missing is not started (its test skips)."""
    root = tmp_path_factory.mktemp("cross-builds")
    builds: dict[str, tuple[Path, Jobs]] = {}
    if shutil.which(AARCH64_CC) and shutil.which("make"):
        cross = root / "aarch64"
        shutil.copytree(export, cross, ignore=shutil.ignore_patterns("*_example", "*.o", "*.a"))
        job = (cross_build_example(cross / "short"), cross / "short" / "make-aarch64.log")
        builds["aarch64"] = (cross, Jobs([job]))
    if shutil.which("arm-none-eabi-gcc") and shutil.which("make"):
        cross = root / "m7"
        ignore = shutil.ignore_patterns("*_example", "*.o", "*.a", "*.so")
        shutil.copytree(export, cross, ignore=ignore)
        jobs = [
            (["make", "-C", str(cross / p), "CC=arm-none-eabi-gcc", f"CFLAGS={M7_FLAGS}",
              "AR=arm-none-eabi-ar", "lib"], cross / p / "make-m7.log")
            for p in PHASES
        ]  # fmt: skip
        builds["m7"] = (cross, Jobs(jobs))
    yield builds
    for _, jobs in builds.values():
        for proc, handle in jobs.procs:
            proc.wait()
            handle.close()


@pytest.fixture(scope="module")
def readme_build(export, cross_builds, tmp_path_factory) -> Path:
    """A copy of the export after every command of its README's build block, run as a user
    would: one after the other, each by ``sh -c`` in the export's folder (the README shows
    shell lines, ``&&`` and comments included), with MAKEFLAGS=-j2. The copy keeps the
    files' times, so the first line (each phase for this machine, which docs/codegen.md's
    block has built in `export`) finds its targets up to date."""
    need("make", AARCH64_CC, "qemu-aarch64", "arm-none-eabi-gcc", "arm-none-eabi-size")
    need("qemu-system-arm")
    folder = tmp_path_factory.mktemp("readme") / "export"
    shutil.copytree(export, folder)
    env = {**os.environ, "MAKEFLAGS": "-j2"}
    for k, command in enumerate(readme_commands(folder / "README.md")):
        log = folder / f"readme-{k}.log"
        with log.open("w") as handle:
            proc = subprocess.run(["sh", "-c", command], cwd=folder, env=env, stdout=handle,
                                  stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                  timeout=900, check=False)  # fmt: skip
        assert proc.returncode == 0, f"{command}: exit {proc.returncode}\n{log.read_text()[-3000:]}"
    return folder


@pytest.mark.slow
def test_readme_build_commands_run_as_written(readme_build):
    """Every command of the export README's build block succeeds (`readme_build`) and
    leaves what the README says: each phase's libraries, long's example rebuilt statically
    for aarch64 (and run), the controller runtime and uuv_sil, the Cortex-M7 firmware."""
    commands = readme_commands(readme_build / "README.md")
    assert len(commands) >= 7 and any(AARCH64_CC in c for c in commands), commands
    short = readme_build / "short"
    assert (short / "libuuv_short_step.so").is_file() and (short / "libuuv_short_step.a").is_file()
    example = (readme_build / "long" / f"{symbol('long')}_example").read_bytes()
    assert example[18:20] == EM_AARCH64  # ELF e_machine
    assert not elf_interpreter(example)  # statically linked
    assert (readme_build / "controller" / "libuuv_controller.a").is_file()
    assert os.access(readme_build / "controller" / "uuv_sil", os.X_OK)
    assert (readme_build / "firmware" / "firmware.elf").is_file()
    qemu_runs = [k for k, c in enumerate(commands) if c.startswith("qemu-aarch64 ")]
    assert qemu_runs and all(
        (readme_build / f"readme-{k}.log").read_text().count("\n") > 1 for k in qemu_runs
    )


@pytest.mark.slow
def test_aarch64_linux_equals_host(export, host, readme_build, cross_builds):
    """long's example as the README's command built it (`readme_build`); short's by the
    same command in a fresh copy (`cross_builds`)."""
    need(AARCH64_CC, "qemu-aarch64")
    cross, jobs = cross_builds["aarch64"]
    jobs.wait()
    built = {"long": readme_build, "short": cross}
    for p in PHASES:
        exe = built[p] / p / f"{symbol(p)}_example"
        assert exe.read_bytes()[18:20] == EM_AARCH64  # ELF e_machine: not a host binary
        records = export / p / "example_input.txt"
        ours = example_outputs(exe, records, runner=("qemu-aarch64",))
        assert_same(ours, host_outputs(host, p, records), f"aarch64 {p}")


@pytest.mark.slow
def test_cortex_m7_firmware_equals_host(readme_build, host):
    """The firmware the README's ``make -C firmware`` built (`build_firmware` finds it up
    to date), run again to compare its outputs."""
    need("make", "arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size")
    need("qemu-system-arm")
    folder = readme_build / "firmware"
    elf = build_firmware(folder)
    linked, mapped = image_identifiers(elf, folder / "firmware.map")
    assert not linked & HEAP_SYMBOLS, linked & HEAP_SYMBOLS
    # DAQP's setup functions call malloc, so the archive-member list may name newlib's
    # malloc.o; --gc-sections must have dropped every section of it from the image.
    members = (folder / "firmware.map").read_text().split("Discarded input sections")[0]
    assert "libm.a(" in members and "libc.a(" in members  # newlib is what is linked
    assert not mapped & HEAP_SYMBOLS, mapped & HEAP_SYMBOLS
    sizes = firmware_size(elf)
    assert sizes["text"] > 10_000 and sizes["bss"] > 64 * 1024, sizes  # code; stack + work
    run = run_firmware(folder, timeout_s=120)
    assert set(run.outputs) == set(PHASES)
    for p in PHASES:
        records = folder / f"records_{p}.txt"
        assert run.statuses[p] == [0] * len(run.outputs[p])
        assert_same(run.outputs[p], host_outputs(host, p, records), f"cortex-m7 {p}")


def _bits(x: float) -> str:
    return struct.pack(">d", x).hex()


def test_firmware_output_is_parsed_exactly():
    values = [1.0, -0.1, 5e-324, -0.0, math.inf]
    text = (
        "noise from QEMU\n"
        f"out long 0 0: {' '.join(map(_bits, values))}\n"
        f"out long 1 3: {_bits(2.5)}\n"
        "done: 0\n"
    )
    outputs, statuses = parse_firmware_output(text)
    assert [o.tolist() for o in outputs["long"]] == [values, [2.5]]
    assert np.signbit(outputs["long"][0][3]) and statuses == {"long": [0, 3]}
    for bad in (text.replace("done: 0", "done: 1"), text.replace("done: 0\n", ""),
                text.replace("out long 1", "out long 2")):  # fmt: skip
        with pytest.raises(CodegenError):
            parse_firmware_output(bad)


def test_records_h_holds_the_exact_records(tmp_path):
    records = ((0.1, -1e-300, 6.0, 2.0 / 3.0), (math.pi, 0.0, -0.0, 1e300))
    phase = FirmwarePhase("long", "uuv_long_step", WorkSizes(arg=11, res=5, iw=0, w=7), 3, records)
    folder = write_firmware(tmp_path, [phase])
    text = (folder / "records.h").read_text()
    assert text == render_records_h([phase])
    body = text.split("uuv_long_step_records[8] = {")[1].split("};")[0]
    literals = [float.fromhex(v) for v in body.replace(",", " ").split()]
    assert literals == [x for r in records for x in r]
    assert "uuv_long_step_iw[1]" in text and "uuv_long_step_w[7]" in text  # never size 0
    rows = (folder / "records_long.txt").read_text().splitlines()
    assert [tuple(map(float, row.split())) for row in rows] == list(records)
    assert "PHASES = long\n" in (folder / "Makefile").read_text()
    with pytest.raises(CodegenError):
        write_firmware(tmp_path, [FirmwarePhase("long", "s", phase.sizes, 3, ((1.0,), ()))])


def test_spread_keeps_first_and_last():
    assert spread(list(range(20)), 4) == [0, 6, 13, 19]
    assert spread(list(range(3)), 4) == [0, 1, 2] and spread(list(range(5)), 1) == [0]


def test_cli_writes_the_firmware(export):
    folder = export / "firmware"
    for name in ("Makefile", "main.c", "startup.c", "firmware.h", "mps2_an500.ld", "records.h"):
        assert (folder / name).is_file(), name
    for p in PHASES:
        rows = (folder / f"records_{p}.txt").read_text().splitlines()
        example = (export / p / "example_input.txt").read_text().splitlines()
        assert 3 <= len(rows) <= 5 and rows[0] == example[0] and rows[-1] == example[-1]


@pytest.mark.slow
def test_phase_makefiles_build_the_libraries_for_cortex_m7(cross_builds):
    """`make lib` of each phase with the Cortex-M7 flags (`cross_builds`, in a fresh copy
    of the export): the step and DAQP (from its sources) compile warning-free under -Werror
    into ARM objects."""
    need("arm-none-eabi-gcc", "make")
    cross, jobs = cross_builds["m7"]
    jobs.wait()
    for p in PHASES:
        obj = cross / p / f"{symbol(p)}.o"
        assert obj.read_bytes()[18:20] == (40).to_bytes(2, "little")  # EM_ARM
        assert (cross / p / "libdaqp.a").is_file() and (cross / p / f"lib{symbol(p)}.a").is_file()


def test_export_refers_to_nothing_outside_it(export):
    """No file of the export names a path outside it (the casadi wheel, the build cache)."""
    import casadi

    outside = [str(Path(casadi.__file__).parent), "site-packages", str(export.parent)]
    for path in export.rglob("*"):
        if (
            path.is_file()
            and path.suffix in (".c", ".h", ".ld", ".md", "")
            and path.stat().st_size < 5e6
        ):
            text = path.read_text(errors="replace")
            assert not [o for o in outside if o in text], path
