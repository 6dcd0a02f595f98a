"""What is specific to the paper: its tables, the design claim, the Pareto front, the reproduction report, README blocks."""

__all__ = ["bench_report", "claim", "discriminate", "report", "report_figures", "six_dof", "tables", "tradeoff",
           "vehicle"]
