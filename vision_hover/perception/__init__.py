"""Perception: image -> blobs -> sub-pixel centroids -> undistortion -> landmark ids."""
