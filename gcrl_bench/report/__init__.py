"""Reporting: scores (rliable), tables, plots and the report of a results folder."""
