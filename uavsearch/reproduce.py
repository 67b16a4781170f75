"""``python -m uavsearch.reproduce table8|figures|escalation|ablations|all``: see
:mod:`uavsearch.experiments.reproduce`."""

import sys

from uavsearch.experiments.reproduce import main

if __name__ == "__main__":
    sys.exit(main())
