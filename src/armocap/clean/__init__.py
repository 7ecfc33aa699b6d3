"""Cleaning: detect misdetections, fill gaps, smooth in rotation space, lock the feet."""
