"""Build of the compiled shortest-path kernel; all other metadata lives in pyproject.toml."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension("shared.planning._dijkstra", sources=["shared/planning/_dijkstra.c"], extra_compile_args=["-O3"]),
    ]
)
