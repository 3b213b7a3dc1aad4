site_name: mixed-autonomy-grl
site_description: A mixed-autonomy on/off-ramp highway and the multilevel graph RL agents that solve it.
docs_dir: docs
site_dir: site
strict: true
theme:
  name: mkdocs
nav:
  - Home: index.md
  - Environment: environment.md
  - Agents: agents.md
  - Benchmark: benchmark.md
  - Experiments: experiments.md
  - Interoperability: interop.md
  - API reference:
      - mixed_autonomy_env: api/env.md
      - hierarchical_agents: api/agents.md
      - benchmark: api/benchmark.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
