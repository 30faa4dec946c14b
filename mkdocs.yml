# The documentation site: docs/ and the docstrings (API reference), built by
# `mkdocs build --strict` (.ci/run; install with `pip install -e '.[docs]'`).
site_name: tensegrity-sim
site_description: >-
  Open testbed for the redundant tensegrity manipulator of Begey et al. (ARK 2021):
  MuJoCo plant, analytic model, Jacobian controllers.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # Units and shapes are in the words of each entry (the developers' guide); a
            # parameter may have no annotation (floats or arrays). Unknown names still fail.
            docstring_options:
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            merge_init_into_class: true
            show_submodules: true
nav:
  - Home: index.md
  - The model's equations: equations.md
  - Notes on the paper: paper-notes.md
  - Architecture: architecture.md
  - Plug-ins: plugins.md
  - Studies:
      - Redundancy: redundancy-study.md
      - Dynamics: dynamics.md
      - Dynamics at speed: dynamics-at-speed.md
      - Gravity: gravity-study.md
      - Design of stacks: design-study.md
      - Taut cables: tension-study.md
      - Integration: integration.md
  - Using it:
      - Rendering: rendering.md
      - Environments: environments.md
      - Benchmarks: benchmarks.md
      - Reliability: reliability.md
  - API reference:
      - controllers: api/controllers.md
      - controllers.model: api/controllers-model.md
      - controllers.laws: api/controllers-laws.md
      - tensegrity_sim.io: api/io.md
      - tensegrity_sim.config: api/config.md
      - tensegrity_sim.plant: api/plant.md
      - tensegrity_sim.preparation: api/preparation.md
      - tensegrity_sim.runs: api/runs.md
      - tensegrity_sim.render: api/render.md
      - tensegrity_sim.envs: api/envs.md
      - tensegrity_sim.analyses: api/analyses.md
      - tensegrity_sim.bench: api/bench.md
      - tensegrity_sim.cli: api/cli.md
