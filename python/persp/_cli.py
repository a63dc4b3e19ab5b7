"""The `persp` console script: runs the Rust command line shipped inside the extension module,
except `persp dataset`, which is Python (`persp.dataset.cli`: it drives Ray and writes Parquet)."""

import sys


def main() -> None:
    args = sys.argv[1:]
    if args[:1] == ["dataset"]:
        from .dataset.cli import main as dataset_main

        sys.exit(dataset_main(args[1:]))
    from ._persp import cli_main

    sys.exit(cli_main(["persp", *args]))


if __name__ == "__main__":
    main()
