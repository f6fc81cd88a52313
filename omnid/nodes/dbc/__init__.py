"""The DBC profile's firmware: the nodes of ``protocol.profile = "dbc"`` and their bank.

State machine (:mod:`~omnid.nodes.dbc.state`), parameter table served over Request/Response
(:mod:`~omnid.nodes.dbc.parameter_table`), one node (:mod:`~omnid.nodes.dbc.node`) and the
bank of three (:mod:`~omnid.nodes.dbc.bank`); :mod:`omnid.nodes` re-exports the public names.
"""
