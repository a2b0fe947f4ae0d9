"""The default viewer layout of a recording, and the facts it is built from.

`blueprint` (`flight_blueprint`, `LayoutFacts`), `extent` (the facts the
writer collects while it records), `framing` (where the 3D view's camera
sits), `plot_marks` (the plots' segment lines and legend corners, decided
at close), `summary_panel` (the summary panel's Markdown).
"""
