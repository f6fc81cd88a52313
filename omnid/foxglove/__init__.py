"""Foxglove: live view over the Foxglove WebSocket protocol, MCAP recordings (``omnid[foxglove]``).

:mod:`~omnid.foxglove.params`, :mod:`~omnid.foxglove.signals` and
:mod:`~omnid.foxglove.can_frames` import no Foxglove code; the rest needs the ``foxglove-sdk``
package (``pip install 'omnid[foxglove]'``). See docs/visualisation.md.
"""
