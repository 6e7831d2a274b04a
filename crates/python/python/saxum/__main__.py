"""``python -m saxum ARGS`` (and the ``saxum`` command the package installs): the Saxum
command line, run in this process by the compiled module. Comparisons and sweeps started
from Python run their child runs this way."""

import sys

from saxum import _saxum


def main() -> None:
    sys.exit(_saxum.cli(sys.argv[1:]))


if __name__ == "__main__":
    main()
