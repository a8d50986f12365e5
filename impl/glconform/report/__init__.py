"""HTML reports of runs: `build_report(run_dir)` for one run, `build_history([run, ...], out_dir)` for any number
of runs (a column per run, what changed between consecutive ones; `build_comparison(a, b, out_dir)` is that of
two). The report reads verdicts and images; it never compares scenes itself."""

from .build import build_comparison, build_history, build_report, start_part_workers
from .model import ReportError, load_run

__all__ = ["build_report", "build_history", "build_comparison", "start_part_workers", "load_run", "ReportError"]
