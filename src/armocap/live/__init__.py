"""The live link: a phone streams body tracking, armocap cleans it a frame at a time
and drives VMC tools, records the raw take and shows a monitor page.

Modules: ``wire`` (the framing both protocols share), ``tyrax`` and ``v1`` (their
messages, decoded into ``clean.live_frame``'s), ``vmc`` (the
OSC output), ``record`` (the take written as it arrives), ``server`` (``armocap
serve``: frames through the live preset, ``clean.live_preset``), ``stream``
(``armocap stream``: a take played as a phone would). The live preset's frame loop
lives below, in ``clean/`` (imported from here, never the other way): files cleaned
with ``--preset live`` go through the same code.
"""
