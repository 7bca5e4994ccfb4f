"""Pydantic models of every message, setting and option, their JSON Schemas, and the flags
the command line and the launchers derive from them."""
