#!/usr/bin/env python3
"""Thin wrapper: `.venv/bin/python launch_scripts/demo_client.py ...` runs arm8r_tools.demo_client
(also installed as the console script arm8r-demo-client). --help for the options."""

import sys

from arm8r_tools.demo_client import main

if __name__ == "__main__":
    sys.exit(main())
