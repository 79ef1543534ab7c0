# The paper's evaluation as a Kubernetes indexed Job: pod I runs shard I/N of the grid
# (JOB_COMPLETION_INDEX is set by Kubernetes). The image holds the repository with tacdiff on
# PATH; the results volume is shared by the pods. When the Job has completed, join the shards:
#   tacdiff experiment merge /results/paper/shard-* --out /results/paper/merged
# A pod that is restarted (backoffLimitPerIndex) continues its shard where it stopped.
apiVersion: batch/v1
kind: Job
metadata:
  name: tacdiff-paper
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimitPerIndex: 3
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: experiment
          image: tacdiff:latest
          workingDir: /tacdiff
          env:
            - name: CONFIG
              value: trees/experiments/paper.yaml
            - name: OUT
              value: /results/paper
            # Must equal `completions`.
            - name: SHARDS
              value: "8"
          command:
            - sh
            - -c
            - tacdiff experiment "$CONFIG" --out "$OUT/shard-$JOB_COMPLETION_INDEX" --shard "$JOB_COMPLETION_INDEX/$SHARDS" --jobs 2
          resources:
            requests: {cpu: "2", memory: 2Gi}
          volumeMounts:
            - {name: results, mountPath: /results}
      volumes:
        - name: results
          persistentVolumeClaim: {claimName: tacdiff-results}
