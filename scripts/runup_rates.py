"""The sweep-rate effect: MuJoCo run-ups at several rates against the exact frequency-domain sweep.

    uv run python scripts/runup_rates.py [--json] [--rates 5 10 20 50 100 200 500]

For each rate the engine runs up 650 -> 1100 rpm; the seat's order level is tracked by the TVDFT
(suv_mj.analyses.runup) and compared with suv_mj.analyses.sweep at the same speeds. Prints the error table and the rate below
which the two agree within 0.5 dB (the README's "The idle-speed band" quotes this output).
"""

from __future__ import annotations

import argparse
import json
import sys


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--json", action="store_true")
    p.add_argument("--rates", type=float, nargs="+", default=[5, 10, 20, 50, 100, 200, 500])
    args = p.parse_args(argv)
    from suv_mj.analyses import runup
    from suv_mj.model import load

    study = runup.rate_study(load(), args.rates)
    if args.json:
        print(json.dumps({**study.to_dict(), "recommended_rpm_s": runup.RECOMMENDED_RATE_RPM_S}))
    else:
        print(study.table())
        print(f"recommended (suv_mj.analyses.runup.RECOMMENDED_RATE_RPM_S): {runup.RECOMMENDED_RATE_RPM_S:g} rpm/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
