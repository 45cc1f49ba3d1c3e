//! How the object agent answers an ego plan: log replay, the paper's heuristic, IDM.
