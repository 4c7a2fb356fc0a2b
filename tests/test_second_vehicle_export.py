"""The second vehicle's C export on the two non-x86 CPUs: `uuv-casadi codegen` of the
BlueROV2 Heavy scenario (six commanded DOFs, 24 states: every size crossing the boundary
differs from the paper's), its short phase's example cross-compiled for aarch64 Linux and
run by qemu-aarch64, and its Cortex-M7 firmware (both phases) run by qemu-system-arm. Every
output must equal the host build's to 1e-9 relative (`test_cross_targets.assert_same`)."""

from __future__ import annotations

import shutil

import pytest

from uuv_casadi.cli import main
from uuv_casadi.codegen.compiler import find_compiler
from uuv_casadi.codegen.example import example_outputs
from uuv_casadi.codegen.firmware import build_firmware, run_firmware

from .conftest import ROOT
from .test_cross_targets import (
    AARCH64_CC,
    EM_AARCH64,
    PHASES,
    Jobs,
    assert_same,
    cross_build_example,
    host_outputs,
    need,
    symbol,
)

SCENARIO = ROOT / "configs" / "bluerov2_docking.yaml"


@pytest.mark.slow
def test_bluerov2_export_equals_host_on_aarch64_and_cortex_m7(tmp_path):
    need("make", AARCH64_CC, "qemu-aarch64", "arm-none-eabi-gcc", "arm-none-eabi-size")
    need("qemu-system-arm")
    export = tmp_path / "export"
    assert main(["codegen", str(SCENARIO), "--out", str(export), "--no-measure"]) == 0
    cross = tmp_path / "aarch64"
    shutil.copytree(export, cross)
    host = {p: export / p / f"{symbol(p)}_example" for p in PHASES}
    builds = Jobs(
        [(["make", "-C", str(export / p), f"CC={find_compiler()}", host[p].name],
          export / p / "make-host.log") for p in PHASES]
        + [(cross_build_example(cross / "short"), cross / "short" / "make-aarch64.log")]
    )  # fmt: skip
    elf = build_firmware(export / "firmware", jobs=1)
    builds.wait()

    records = export / "short" / "example_input.txt"
    exe = cross / "short" / f"{symbol('short')}_example"
    assert exe.read_bytes()[18:20] == EM_AARCH64  # not a host binary
    ours = example_outputs(exe, records, runner=("qemu-aarch64",))
    assert_same(ours, host_outputs(host, "short", records), "aarch64 short")
    assert ours[0].size > 6 * 4  # six inputs x four moves, then y_pred, slack, ...

    assert elf.is_file()
    run = run_firmware(export / "firmware", timeout_s=180)
    assert set(run.outputs) == set(PHASES)
    for p in PHASES:
        assert run.statuses[p] == [0] * len(run.outputs[p])
        firmware_records = export / "firmware" / f"records_{p}.txt"
        assert_same(run.outputs[p], host_outputs(host, p, firmware_records), f"cortex-m7 {p}")
