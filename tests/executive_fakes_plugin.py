"""``python -m executive --plugin executive_fakes_plugin ...``: registers the test fakes (tests/ on PYTHONPATH)."""

from executive_fakes import register

register()
