"""The build steps of the project's FMUs: ``python -m fmu_src.packaging.build``.

May import anything (pythonfmu, the embedded packages as data to package); the
embedded code never imports this package.
"""
