"""Experiments that reproduce the papers' tables, and the evaluation of skills."""
