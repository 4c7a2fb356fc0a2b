"""The controller rebuilt from an identified vehicle file over the model-error campaign.

Identifies the vehicle from LOG (`uuv-casadi identify`, the prior models/han2025_uuv.yaml,
every group the excitation flight excites), then flies
configs/robustness/model_error_identification.yaml's trials with the controller's vehicle
replaced by the identified file and the plant left as that campaign states it (its truth,
with the campaign's model errors drawn on top): the same trials as the campaign flown with
the nominal file, so the two trials.csv compare row by row.

    python scripts/identified_campaign.py --log runs/excitation/run.mcap --trials 200

Writes OUT/identified (identify's files), OUT/identified_campaign.yaml (the layer) and
OUT/montecarlo (the campaign's files). Figures: docs/vehicle-from-description-or-log.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from uuv_casadi.cli import main

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGN = ROOT / "configs" / "robustness" / "model_error_identification.yaml"
PRIOR = ROOT / "models" / "han2025_uuv.yaml"
GROUPS = "added_mass,linear_damping,quadratic_damping,net_buoyancy,cb_offset"


def layer(identified: Path) -> str:
    """The campaign with the controller's vehicle replaced; the plant restated with its
    vehicle's path absolute (a `plant.vehicle` resolves from the file being loaded)."""
    plant = yaml.safe_load(CAMPAIGN.read_text(encoding="utf-8"))["plant"]
    plant["vehicle"] = str((CAMPAIGN.parent / plant["vehicle"]).resolve())
    text = {"schema": 2, "base": str(CAMPAIGN), "vehicle": str(identified.resolve()),
            "plant": plant}  # fmt: skip
    return yaml.safe_dump(text, sort_keys=False)


def run(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--log", required=True, type=Path, help="the excitation flight's log")
    parser.add_argument("--trials", type=int, default=None, help="default: the campaign's")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=Path("runs/identified-campaign"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    identified = args.out / "identified"
    code = main(["identify", str(args.log), "--vehicle", str(PRIOR), "--params", GROUPS,
                 "--out", str(identified), "--force"])  # fmt: skip
    if code != 0:
        return code
    scenario = args.out / "identified_campaign.yaml"
    scenario.write_text(layer(identified / "IDENTIFIED.yaml"), encoding="utf-8")
    command = ["montecarlo", str(scenario), "--controllers", "qlpv_mpc", "--quiet",
               "--out", str(args.out / "montecarlo")]  # fmt: skip
    if args.trials is not None:
        command += ["--trials", str(args.trials)]
    if args.workers is not None:
        command += ["--workers", str(args.workers)]
    return main(command)


if __name__ == "__main__":
    raise SystemExit(run())
