//! Charts of studies (plotters).
