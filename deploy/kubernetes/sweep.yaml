# A chutesim Monte Carlo sweep as a Kubernetes Indexed Job, with a merge Job, sharing one
# volume. Pod k (JOB_COMPLETION_INDEX = k, 0-based) runs slice k+1 of 8 of the case list
# (`--shard auto --shard-count 8`: a pod is not told the completion count, so it is given
# here and must equal spec.completions) and writes /results/shard-k.csv, then
# /results/shard-k.done. The merge Job waits (bounded) for all 8 markers and joins the
# tables into /results/results.csv.
#
#   docker build -f deploy/Dockerfile -t chutesim:0.1.0 .     # and push it where the cluster pulls from
#   kubectl apply -f deploy/kubernetes/sweep.yaml
#   kubectl wait --for=condition=complete job/chutesim-merge --timeout=2h
#
# To change the number of shards, change spec.completions, --shard-count and SHARDS
# together. The volume must be ReadWriteMany (NFS, CephFS, EFS...) when pods land on
# several nodes.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: chutesim-results
spec:
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 1Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: chutesim-sweep
spec:
  completionMode: Indexed
  completions: 8
  parallelism: 8
  backoffLimit: 16
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: sweep
          image: chutesim:0.1.0
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec chutesim sweep /opt/chutesim/configs/23ft-ribbon.toml
              --monte-carlo 10000 --seed 1
              --shard auto --shard-count 8 --threads 2
              -o /results/shard-${JOB_COMPLETION_INDEX}.csv
              && touch /results/shard-${JOB_COMPLETION_INDEX}.done
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: chutesim-results
---
apiVersion: batch/v1
kind: Job
metadata:
  name: chutesim-merge
spec:
  backoffLimit: 2
  activeDeadlineSeconds: 14400
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: chutesim:0.1.0
          command: ["/bin/sh", "-c"]
          env:
            - name: SHARDS
              value: "8"
          args:
            - >-
              until [ "$(ls /results/shard-*.done 2>/dev/null | wc -l)" -ge "$SHARDS" ]; do sleep 10; done;
              exec chutesim sweep-merge /results/shard-*.csv -o /results/results.csv
          resources:
            requests:
              cpu: 100m
              memory: 64Mi
          volumeMounts:
            - name: results
              mountPath: /results
      volumes:
        - name: results
          persistentVolumeClaim:
            claimName: chutesim-results
