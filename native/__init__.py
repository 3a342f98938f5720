"""Compiling the hot loop (mypyc) and loading it in place of the sources: build.py, loader.py."""
