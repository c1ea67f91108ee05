"""LIPM boundedness planning with CasADi (thesis chapter 2, 4.3.1.1-4.3.1.2)."""
