"""Run the wgraster benchmark: ``python benchmarks/bench.py --help``."""

from wgraster.bench import main

raise SystemExit(main())
