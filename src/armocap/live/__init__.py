"""The live link: a phone streams body tracking, armocap cleans it a frame at a time
and drives VMC tools, records the raw take and shows a monitor page.

Modules: ``wire`` (the framing both protocols share), ``tyrax`` and ``v1`` (their
messages), ``pipeline`` (a received frame -> a cleaned pose on a rig), ``vmc`` (the
OSC output), ``record`` (the take written as it arrives), ``server`` (``armocap
serve``), ``stream`` (``armocap stream``: a take played as a phone would).
"""
