# A sweep as a Kubernetes Indexed Job: pod i of N runs shard i/N (JOB_COMPLETION_INDEX) into
# /results/shard-i on a volume every pod writes to; then one merge (below, or by hand):
#
#   kubectl apply -f examples/kubernetes/sweep-job.yaml
#   kubectl wait --for=condition=complete job/lida-sweep --timeout=24h
#   kubectl apply -f examples/kubernetes/merge-job.yaml
#
# Not tested: there is no cluster where lida is developed (docs/distributed.md). The image
# must hold this build of lida and the sweep's files under /work; the claim `lida-results` is
# any ReadWriteMany volume (NFS, CephFS). Change parallelism/completions to the shard count.
apiVersion: batch/v1
kind: Job
metadata:
  name: lida-sweep
spec:
  completionMode: Indexed
  completions: 10
  parallelism: 10
  backoffLimit: 6
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: lida:latest
          workingDir: /work
          env:
            - name: SHARDS
              value: "10"
          command: ["sh", "-c"]
          args:
            - exec lida sweep experiments/paper.toml --shard "$JOB_COMPLETION_INDEX/$SHARDS" --jobs 1 --out "/results/shard-$JOB_COMPLETION_INDEX"
          resources:
            requests: { cpu: "1" }
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: lida-results }
