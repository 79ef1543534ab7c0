# expect: {dir}/tree-script-missing.yaml:4:5: script file {dir}/missing.rhai not found
root:
  script:
    file: missing.rhai
