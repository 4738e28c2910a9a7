# The merge of sweep-job.yaml's shards into /results/results.sqlite: apply it once lida-sweep
# completed (Kubernetes orders no Jobs; `kubectl wait`, or a workflow engine such as Argo,
# does). Not tested: there is no cluster where lida is developed.
apiVersion: batch/v1
kind: Job
metadata:
  name: lida-sweep-merge
spec:
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: lida:latest
          command: ["sh", "-c", "exec lida sweep merge /results /results/shard-*"]
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: lida-results }
