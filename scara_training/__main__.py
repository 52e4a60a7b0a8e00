import sys

from scara_training.cli import main

sys.exit(main())
