"""The text of every experiment: Markdown tables, sentences computed from them, and the sections of a results
file (docs/results.md), one module per experiment:

- :mod:`.study`: ``locotest report``, the study's tables (5 to 8) and the figures, then the others;
- :mod:`.proportions`: characters of other proportions; :mod:`.terrain`: slopes and stairs;
- :mod:`.beyond`: the robustness map and the engine-knob sensitivity; :mod:`.bench`: ``locotest bench``'s tables.

The experiments (:mod:`locotest.experiments`) compute the tables; nothing here runs a walk of its own but the
report's figures."""
from .study import build_report, original_note, run_time_line, study_note, write_results_section

__all__ = ["build_report", "original_note", "run_time_line", "study_note", "write_results_section"]
