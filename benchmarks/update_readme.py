"""Copy the generated benchmark tables into README.md, between their markers.

The README shows the output of ``benchmarks/paper_table.py``, ``benchmarks/plan_speed.py``,
``benchmarks/sim_speed.py``, ``benchmarks/robustness.py``, ``benchmarks/robustness_two_wheeler.py``, ``benchmarks/fig11.py`` and ``benchmarks/peers.py`` verbatim; this script is the only thing that writes those
sections (``tests/test_readme.py`` checks they match the generated files)::

    python benchmarks/paper_table.py --figures docs/figures --output benchmarks/paper_table.md
    python benchmarks/plan_speed.py --output benchmarks/plan_speed.md
    python benchmarks/sim_speed.py --output benchmarks/sim_speed.md
    python benchmarks/robustness.py --output benchmarks/robustness.md
    python benchmarks/robustness_two_wheeler.py --lines segway_figure8.jsonl --output benchmarks/robustness_two_wheeler.md
    python benchmarks/fig11.py --output benchmarks/fig11.md
    python benchmarks/peers.py --output benchmarks/peers.md   # not in CI
    python benchmarks/two_wheeler.py --output benchmarks/two_wheeler.md
    python benchmarks/mujoco_differential.py --output benchmarks/mujoco_differential.md
    python benchmarks/update_readme.py
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = ("paper_table", "plan_speed", "sim_speed", "robustness", "robustness_two_wheeler", "fig11", "peers",
            "two_wheeler", "mujoco_differential")


def generated(name: str) -> str:
    """The generated file's content without its 'do not edit' comment line."""
    text = (ROOT / "benchmarks" / f"{name}.md").read_text()
    return "\n".join(line for line in text.splitlines() if not line.startswith("<!-- Generated")).strip()


def sync(readme: str) -> str:
    for name in SECTIONS:
        pattern = re.compile(rf"(<!-- BEGIN {name} -->\n)(?:.*?\n)?(<!-- END {name} -->)", re.S)
        if not pattern.search(readme):
            raise SystemExit(f"README.md has no <!-- BEGIN {name} --> ... <!-- END {name} --> markers")
        readme = pattern.sub(lambda m: m.group(1) + generated(name) + "\n" + m.group(2), readme)
    return readme


def main() -> int:
    path = ROOT / "README.md"
    text = path.read_text()
    new = sync(text)
    if new != text:
        path.write_text(new)
        print("README.md updated")
    else:
        print("README.md already up to date")
    return 0


if __name__ == "__main__":
    sys.exit(main())
