# NOT TESTED HERE (no Kubernetes cluster in this project's CI): a sketch to adapt.
#
# A sweep as a Kubernetes Indexed Job: `completions` pods, each with JOB_COMPLETION_INDEX
# 0..N-1 set by Kubernetes, each running one shard (`cosim run --shard auto --shards N`, shard
# I = index + 1) into a folder of its own on a shared volume. When the Job is complete, the
# merge (merge-job.yaml beside this file) joins the folders:
#
#   kubectl apply -f examples/kubernetes/indexed-job.yaml
#   kubectl wait --for=condition=complete --timeout=1h job/cosim-sweep
#   kubectl apply -f examples/kubernetes/merge-job.yaml
#   kubectl wait --for=condition=complete --timeout=10m job/cosim-merge && kubectl logs job/cosim-merge
#
# The image: any image with the cosim binary, the FMUs and the study laid out as in this
# repository (the study's FMU paths are relative to the study file), e.g. built from
#   FROM debian:bookworm-slim
#   COPY target/release/cosim /opt/cosim/target/release/cosim
#   COPY target/fmu/ /opt/cosim/target/fmu/
#   COPY examples/slurm/ensemble.toml /opt/cosim/examples/slurm/ensemble.toml
# Every pod must run the same study file and the same FMUs: `cosim merge` checks the manifest
# (SHA-256 of the study and of each FMU) of every folder and refuses a mix.
#
# N appears twice: `completions` (and `parallelism`, at most N) and `--shards`; keep them equal.
# An evicted or preempted pod is replaced for its index and, with --resume, runs only the
# cases its folder does not already hold as final (SIGTERM makes cosim stop at the next step
# and keep the finished cases; give it terminationGracePeriodSeconds to do so).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: cosim-results
spec:
  accessModes: ["ReadWriteMany"]   # every pod of the Job and the merge mount it
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: cosim-sweep
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8                  # retries over all indexes (backoffLimitPerIndex on k8s >= 1.29)
  template:
    spec:
      restartPolicy: OnFailure
      terminationGracePeriodSeconds: 60
      containers:
        - name: shard
          image: registry.example.com/cosim:latest
          workingDir: /opt/cosim
          # `$$` is Kubernetes' escape for `$`: the shell sees $((JOB_COMPLETION_INDEX + 1)).
          command: ["sh", "-c"]
          args:
            - >-
              exec /opt/cosim/target/release/cosim run examples/slurm/ensemble.toml
              --shard auto --shards 4 --resume --jobs 1
              --out /results/ensemble/shard-$$((JOB_COMPLETION_INDEX + 1))
          resources:
            requests: { cpu: "1", memory: 256Mi }
            limits: { memory: 512Mi }
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: cosim-results
