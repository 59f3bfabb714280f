#!/usr/bin/env python
"""Where a partition loses: a trained e-puck model's leaves against a pose-tabular oracle.

The command lives in experiments/audit_epuck.py (installed as `saccade-audit-epuck`); `--help` lists its flags.
"""

from experiments.commands import run

if __name__ == "__main__":
    raise SystemExit(run("audit_epuck"))
