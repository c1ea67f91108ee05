"""Whole-body cooperation control by QP (thesis 3.2, 4.2, 4.3.1.3-4.3.1.5)."""
