"""Fit the map tilt (``backend.planning.map_tilt``) to the paper's study maps or to maps of the
study generator's defaults, printing each fitting round's drawn mean detour and view patterns
against the maps'. Usage: python bench/map_tilt_fit.py [--maps paper|study] [--rounds N]
[--chains N]. The shipped ``PAPER_TILT`` and ``STUDY_TILT`` came from 10 rounds (12 and 3
chains per map).
"""

from __future__ import annotations

import argparse

from backend.domain import generate_map_set
from backend.map_library import load_maps
from backend.planning.map_tilt import fit_tilt
from backend.planning.worlds import MapPrior, derive_prior
from backend.study.definitions.sections import GeneratedMapsConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--maps", choices=("paper", "study"), default="paper")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--chains", type=int, default=10)
    args = parser.parse_args()
    if args.maps == "paper":
        library = load_maps()
        maps = [library[f"MAP{i}"] for i in range(1, 14)]
        prior = MapPrior()
    else:
        maps = generate_map_set(60, seed=99, **GeneratedMapsConfig().generator_options())
        prior = derive_prior(maps)
    tilt, log = fit_tilt(maps, prior, rounds=args.rounds, chains=args.chains)
    print("\n".join(log))
    print(tilt)


if __name__ == "__main__":
    main()
