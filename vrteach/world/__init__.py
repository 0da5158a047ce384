"""The world: part classes and message dispatch, layouts, scenes and geometry."""
