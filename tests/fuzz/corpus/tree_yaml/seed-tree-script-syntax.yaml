# expect: {dir}/broken.rhai:3:13: Unexpected ';'
root:
  script:
    file: broken.rhai
