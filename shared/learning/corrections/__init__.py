"""Learning from corrections (thesis chapter 9) and the rules proposed from them (10.2)."""
