"""warpanim's motion library (installed as ``warpanim.motions``); movements arrive with the movements issue."""
