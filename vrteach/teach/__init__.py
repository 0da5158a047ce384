"""The teaching environment: glove streams, recognisers, task automata, the scripted
operator and storyboards (phases 1 and 2 of vrteach)."""

from vrteach.teach.glove import GloveStream, read_glove
from vrteach.teach.session import (
    CASES,
    LiveRecognition,
    Recognition,
    demonstrate,
    load_case,
    recognise,
)

__all__ = [
    "CASES",
    "GloveStream",
    "LiveRecognition",
    "Recognition",
    "demonstrate",
    "load_case",
    "read_glove",
    "recognise",
]
