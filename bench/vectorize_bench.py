"""Entry point of the vectorize benchmark; the bench itself is :mod:`path_detail.vectorize.bench` (its docstring
says what it measures and how to run it)."""

from path_detail.vectorize.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
