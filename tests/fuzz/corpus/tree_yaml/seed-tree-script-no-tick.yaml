# expect: {dir}/no-tick.rhai:1:1: script defines no `fn tick(p)`
root:
  script:
    file: no-tick.rhai
