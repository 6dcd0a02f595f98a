"""The reproduction report's section on the paper's modal test, rendered alone and put in place.

    uv run python scripts/experiment_section.py            # print the section
    uv run python scripts/experiment_section.py --write    # replace it in reports/REPRODUCTION.md

``suv-mj reproduce --update`` renders the whole report, this section included
(:func:`suv_mj.paper.experiment.report_section`, the update of the shipped model against Table 3's experiment
column); this script renders the one section, as that command renders it, and replaces only the text between its
markers (``<!-- section:paper_test -->``), for a change to that section alone.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parent.parent
REPORT = ROOT / "reports" / "REPRODUCTION.md"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--write", action="store_true", help="replace the section in reports/REPRODUCTION.md")
    args = p.parse_args(argv)
    from suv_mj.model import load
    from suv_mj.paper import report
    from suv_mj.paper.experiment import report_section
    from suv_mj.util.io import atomic_write_text

    section = report.Section("paper_test", report_section(load())).render()
    if not args.write:
        print(section)
        return 0
    text = REPORT.read_text(encoding="utf-8")
    begin, end = "<!-- section:paper_test -->\n", "<!-- /section:paper_test -->\n"
    i, j = text.index(begin), text.index(end) + len(end)
    new = text[:i] + section + text[j:]
    if new != text:
        atomic_write_text(REPORT, new)
    print(f"{REPORT.relative_to(ROOT)} {'refreshed' if new != text else 'current'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
