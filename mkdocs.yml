site_name: aifgraph
site_description: Active-inference agents that learn the structure of their world, on a growable factor-graph engine
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
  results/*.json
  results/*.jsonl
  results/**/*.jsonl
  results/*.csv

hooks:
  - docs/hooks/namespace.py

theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [build/docs-namespace]
          options:
            docstring_style: google
            # The docstrings give types in the signatures, and name parameters that share a meaning together
            # ("use_utility, use_states_info_gain: ..."): griffe's warnings about either are not errors here.
            docstring_options:
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_submodules: false
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

nav:
  - Home: index.md
  - Tutorials:
      - Compose a model: tutorials/compose.md
      - Swap planners: tutorials/planners.md
      - Cross-check against pymdp: tutorials/pymdp.md
      - The engine: tutorials/engine.md
      - The CSCG: tutorials/cscg.md
      - The navigation agent: tutorials/navigation.md
      - Real MiniGrid worlds: tutorials/minigrid.md
  - The paper's agent: paper_agent.md
  - Under uncertainty: uncertainty.md
  - Results:
      - The paper's experiment: results/summary.md
      - The ablation ladder: results/ablation.md
      - Noise: results/noise.md
      - Door changes: results/door_changes.md
      - MiniGrid at cell level: results/minigrid/summary.md
  - API reference:
      - aifgraph: api/index.md
      - aifgraph.factorgraph: api/factorgraph.md
      - aifgraph.models.pomdp: api/pomdp.md
      - aifgraph.models.navigation: api/navigation.md
      - aifgraph.models.cscg: api/cscg.md
      - aifgraph.models.cells: api/cells.md
      - aifgraph.planners: api/planners.md
      - aifgraph.envs: api/envs.md
      - aifgraph.experiments: api/experiments.md
