"""The `persp` console script: runs the Rust command line shipped inside the extension module."""

import sys


def main() -> None:
    from ._persp import cli_main

    sys.exit(cli_main(["persp", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
