"""Measuring any JSBSim fixed-wing model: facts, trims, flown turns, steps, gains, draft card."""
