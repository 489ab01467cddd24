"""``lbganim studio``: a local web page to watch a stipple converge, tune its parameters
live and hand them to the commands (exports, the TOML config, renders of ``lbganim video``).

:mod:`.server` (the Starlette app and its checks), :mod:`.session` (one tab), :mod:`.engine`
(the still stippler, streamed), :mod:`.table` (the panel from the parameter table),
:mod:`.jobs` (renders: the video command itself). Needs the ``studio`` extra.
"""
