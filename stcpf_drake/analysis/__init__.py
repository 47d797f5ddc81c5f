"""Analysis of runs: metrics of Sections III-IV and figures in the spirit of the paper."""
from .metrics import (inter_event_times, lyapunov, lyapunov_bound, max_disagreement, summary,
                      tau_inf)

__all__ = ["inter_event_times", "lyapunov", "lyapunov_bound", "max_disagreement", "summary",
           "tau_inf"]
