"""What the coupling writes and reads back: atomic files and the CSV reader (``files``), the
time-series recorder (``recorder``), the GIF frames and their renderer (``gif``), VTK snapshots
(``vtk``) and the figures (``plots``). Nothing here steps physics; plots and the GIF read only what
the run wrote, so a finished run can be redrawn."""
