"""Example scenes (installed as ``warpanim.scenes``); scene files arrive with the scene issue."""
