"""The dissertation's study: its design, tables, figures and the published values."""
