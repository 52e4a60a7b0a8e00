import sys

from scara_evals.cli import main

sys.exit(main())
