"""The benchmark's cached recording: written once, read back equal, each stored array
decompressed once (indexing the archive per step and input kept a whole decompressed array
alive per slice: 6 GB of resident memory for a 1200-step recording)."""

from __future__ import annotations

import numpy as np

import uuv_casadi.bench as bench
from uuv_casadi.codegen.export import example_inputs
from uuv_casadi.formulation.phase import Phase
from uuv_casadi.simulation.tracking import TrackingRecord


def test_recording_is_read_back_with_one_decompression_per_array(
    scenario, qp_solvers, tmp_path, monkeypatch
):
    monkeypatch.setenv("UUV_CASADI_BUILD_DIR", str(tmp_path))
    record = TrackingRecord()
    for phase, solver in qp_solvers.items():
        steps = example_inputs(solver, 7)
        record.inputs += steps
        record.phases += [phase] * len(steps)
    monkeypatch.setattr(bench, "tracking_run", lambda *args: record)
    written = bench.recorded_inputs(scenario, qp_solvers)

    reads = []
    real_load = np.load

    class Counting:
        def __init__(self, archive):
            self.archive, self.files = archive, archive.files

        def __getitem__(self, name):
            reads.append(name)
            return self.archive[name]

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.archive.close()

    monkeypatch.setattr(bench.np, "load", lambda path: Counting(real_load(path)))
    read = bench.recorded_inputs(scenario, qp_solvers)
    assert (
        len(reads)
        == len(set(reads))
        == len(Counting(real_load(next(tmp_path.glob("*.npz")))).files)
    )
    for phase in Phase:
        assert len(read[phase]) == len(written[phase]) == 7
        for a, b in zip(read[phase], written[phase], strict=True):
            for x, y in zip(a.values(), b.values(), strict=True):
                np.testing.assert_array_equal(
                    np.asarray(x, dtype=float), np.asarray(y, dtype=float)
                )
