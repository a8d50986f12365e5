"""HTML reports of runs: `build_report(run_dir)` for one run, `build_comparison(run_a, run_b, out_dir)` for what
changed between two. The report reads verdicts and images; it never compares scenes itself."""

from .build import build_comparison, build_report
from .model import ReportError, load_run

__all__ = ["build_report", "build_comparison", "load_run", "ReportError"]
