# A cdsim sweep as a Kubernetes Indexed Job: `completions` pods, each one shard (cdsim reads
# JOB_COMPLETION_INDEX; --shards must equal completions, which Kubernetes does not export), each
# writing OUT/shard-<index> on a shared volume. A retried pod resumes its shard. Join them
# afterwards with `cdsim sweep merge /results/uncertainty/shard-* --out /results/uncertainty`.
# The image is one with the cdsim binary and the repository's assets/ at /opt/cdsim (build it
# from this repository; none is published). Validated in CI against the Job schema
# (kubernetes-validate --strict, .ci/run).
apiVersion: batch/v1
kind: Job
metadata:
  name: cdsim-sweep-uncertainty
  labels:
    app.kubernetes.io/name: cdsim
spec:
  completionMode: Indexed
  completions: 16
  parallelism: 16
  backoffLimitPerIndex: 2
  maxFailedIndexes: 4
  template:
    metadata:
      labels:
        app.kubernetes.io/name: cdsim
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: cdsim:latest
          workingDir: /opt/cdsim
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec cdsim sweep assets/sweeps/uncertainty.toml
              --out "/results/uncertainty/shard-${JOB_COMPLETION_INDEX}"
              --shards 16 --threads 4
          resources:
            requests:
              cpu: "4"
              memory: 4Gi
            limits:
              cpu: "4"
              memory: 4Gi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: cdsim-results
