# SPDX-License-Identifier: MIT
"""``python -m fenicsvoid``: the ``fenicsvoid`` command."""

import sys

from fenicsvoid.cli import main

sys.exit(main())
