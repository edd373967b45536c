"""`python -m codegen` is the `generate` command."""

import sys

from codegen.cli import main

sys.exit(main())
