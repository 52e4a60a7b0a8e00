import sys

from scara_training.run import main

sys.exit(main())
