"""The configuration every model of the project shares: closed (an unknown field is an error),
frozen, and built on first use. A robot imports some forty models and uses about ten; building
every validator at import was a tenth of its start-up CPU, paid 64 times by a troupe of 64."""

from pydantic import ConfigDict

CLOSED = ConfigDict(extra="forbid", frozen=True, defer_build=True)
#: Messages and the game's settings: no coercion either (a "1" is not an iteration).
STRICT = ConfigDict(extra="forbid", frozen=True, defer_build=True, strict=True)
