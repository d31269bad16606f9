"""The telemanipulation study (seed 002, sections 1 and 8): scripted operator sessions
replayed through the slave server, their tracking error and latency.

``TeleStudyConfig`` (``smoke()``, ``quick()``, ``paper()``) and ``run(config, out)``; the
names load on first use, so importing the configuration brings no torch or simulator.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "claims": ["CAPTIONS", "CLAIMS", "GOALS", "PAPER", "SESSION_LABELS"],
        "config": [
            "REPRODUCE_SESSIONS",
            "SESSION_NAMES",
            "TeleStudyConfig",
            "scale_of",
            "session_kinds",
        ],
        "figures": ["plot_tracking"],
        "part": ["PART"],
        "session": ["SessionLog", "replay_session", "run_session", "session_metrics"],
        "study": ["SESSION_KEYS", "run", "run_piece"],
    },
)
