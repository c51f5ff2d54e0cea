# NOT TESTED HERE: the merge of indexed-job.yaml, to apply once that Job is complete
# (Kubernetes has no job dependencies; `kubectl wait --for=condition=complete job/cosim-sweep`).
# Joins /results/ensemble/shard-* (the glob puts shard-1 first) into /results/ensemble/shard-1/sweep.csv, statistics.csv and
# sensitivity.csv; when cases are missing it fails and names the shards to run again.
apiVersion: batch/v1
kind: Job
metadata:
  name: cosim-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: registry.example.com/cosim:latest
          command: ["sh", "-c"]
          args:
            - >-
              exec /opt/cosim/target/release/cosim merge /results/ensemble/shard-*
          resources:
            requests: { cpu: "1", memory: 256Mi }
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: cosim-results
