"""The rule engine: defrule/defprimitive compiler, matcher, rewriting, programs, checks."""
