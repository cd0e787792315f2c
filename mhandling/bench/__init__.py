"""Every benchmark and its tables (``mhandling bench``): planning, simulation, environments,
motions and runs. See docs/benchmarks.md."""

from mhandling._compat import moved_names

#: the names of the 0.1 module ``mhandling.bench``, importable from here until 0.3
#: (with a deprecation warning); they live in :mod:`mhandling.bench.planning`
__getattr__ = moved_names(
    __name__,
    dict.fromkeys(
        (
            "BenchRow",
            "DEFAULT_SIZES",
            "Growth",
            "LARGE_SIZES",
            "QUALITY_SET",
            "QUICK_QUALITY_SET",
            "QUICK_SIZES",
            "QualityRow",
            "SCALE_SIZES",
            "SWEEP_SIZES",
            "Size",
            "TARGET_CPSAT_S",
            "TARGET_LARGE_S",
            "TARGET_MS",
            "TARGET_SEARCH_RATIO",
            "TARGET_SEARCH_S",
            "bench_plan",
            "bench_quality",
            "bench_table",
            "fit_growth",
            "growth_table",
            "invalid_rows",
            "profile_plan",
            "quality_one",
            "quality_table",
            "run_one",
        ),
        "mhandling.bench.planning",
    ),
)
