"""Servo buses: one ``Bus`` interface, backends chosen by protocol name (see ``registry``)."""
