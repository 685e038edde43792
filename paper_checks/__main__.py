import sys

from paper_checks.report import main

sys.exit(main())
