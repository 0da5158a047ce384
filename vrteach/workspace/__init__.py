"""The live teaching workspace: a local page over a session that owns scene and recogniser."""
