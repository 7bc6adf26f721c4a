"""``python -m feedmix``: the ``feedmix`` command, for environments without the console script."""

from .cli import main

if __name__ == "__main__":  # pragma: no cover - run as a script
    main(prog_name="feedmix")
