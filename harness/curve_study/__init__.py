"""`harness curve-study`: Future Work 4, centripetal forces in curves against road crossfall."""
