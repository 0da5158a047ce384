"""The live teaching workspace: the page, its server and the input sources behind it."""
