//! Outputs: VTK frames for ParaView, CSV time series.
