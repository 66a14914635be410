#!/usr/bin/env python3
"""Thin wrapper: `.venv/bin/python launch_scripts/set_goal.py ...` runs arm8r_tools.set_goal
(also installed as the console script arm8r-set-goal). --help for the options."""

import sys

from arm8r_tools.set_goal import main

if __name__ == "__main__":
    sys.exit(main())
