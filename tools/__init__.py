"""Command-line tools, run as scripts (``python tools/NAME.py``).

``cliargs`` holds the argument types they share with the benchmarks."""
