"""Reporting: the accuracy table, the plots and the report of recorded runs."""
