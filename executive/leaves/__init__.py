"""The executive's leaf behaviours; importing this package registers them all."""

from executive.leaves import act, decide, fold, observe, data  # noqa: F401
