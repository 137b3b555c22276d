"""Entry point of the encode benchmark; the bench itself is :mod:`path_detail.encode.bench` (its docstring
says what it measures and how to run it)."""

from path_detail.encode.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
