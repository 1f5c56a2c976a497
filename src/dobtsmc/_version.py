"""The package version: a leaf module (the kernel and its cache key read it without importing the package top)."""

__all__ = []

__version__ = "0.1.0"
