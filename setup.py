"""Build of the compiled shortest-path kernel; all other metadata lives in pyproject.toml."""

from setuptools import Extension, setup

setup(
    ext_modules=[
        Extension(
            "shared.planning._dijkstra",
            sources=["shared/planning/_dijkstra.c", "shared/planning/_astar.c"],
            depends=["shared/planning/_heap.h"],
            extra_compile_args=["-O3"],
        ),
    ]
)
