"""Controllers: Chapter 6 image-based laws and the truth-fed laws of Chapters 2-4."""
