#!/usr/bin/env python3
"""Thin wrapper: `.venv/bin/python launch_scripts/record_mcap.py ...` runs arm8r_tools.record_mcap
(also installed as the console script arm8r-record-mcap). --help for the options."""

import sys

from arm8r_tools.record_mcap import main

if __name__ == "__main__":
    sys.exit(main())
