"""One controller per folder of the panel (:mod:`app.scene.panel`), each binding its widgets
to the tab (:class:`~app.scene.tab.Tab`) with ``bind(folder, tab, ...)``:

- :mod:`~.task` — pickers, **Plan**, **Save**, auto-replan, status
- :mod:`~.verdict` — verdict table and tilt plot (click to seek)
- :mod:`~.replay` — play, pause, restart, step, speed, plan CSV
- :mod:`~.feasibility_map` — the map of passive placements
- :mod:`~.coverage` — the library's coverage map (regions by their lower bound)
- :mod:`~.passive`, :mod:`~.primary` — the containers (shared: :mod:`~.containers`), the
  passive's pose, the start pose
- :mod:`~.view` — camera, what is drawn, legend
- :mod:`~.upload` — a demonstration uploaded file by file
- :mod:`~.open_plan` — a stored plan by id

A controller uses another only one way (task → verdict, map; replay → verdict, view;
open_plan → task); what spans folders goes through the tab.
"""
