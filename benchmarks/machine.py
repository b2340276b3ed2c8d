"""Machine facts printed in every benchmark's header, so a reader knows where a number came from."""

from __future__ import annotations

import os
import platform

import numpy as np


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo), else what :mod:`platform` knows."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_facts() -> str:
    """Python, Pinocchio and numpy versions, OS, CPU model and CPU counts, in one line."""
    import pinocchio as pin

    cpus = os.cpu_count()
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cpus
    return (
        f"Python {platform.python_version()}, pinocchio {pin.__version__}, numpy {np.__version__}, "
        f"{platform.system()} {platform.machine()} ({cpu_model()}), {cpus} CPUs ({usable} usable)"
    )


def emit(lines: list[str], output=None) -> str:
    """Print a report's lines and, if ``output`` (a path) is given, write them there too; returns the text."""
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if output:
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(text, encoding="utf-8")
    return text
