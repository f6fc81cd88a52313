"""The ``omnid run`` daemon: bus attach, clock, tasks, lockstep, shutdown, counters.

The composition root of omnid. Import :mod:`omnid.daemon.core` for the daemon itself; this
package module stays light so that the config registry can import :mod:`.params` cheaply.
"""
