"""Reproduction of Vollmöller (2004): the five test problems, metrics, figures and report."""
