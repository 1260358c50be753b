"""Figures: result objects -> matplotlib figures; plots only draw, never compute."""
