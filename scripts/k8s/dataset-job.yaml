# toast-rt dataset generation on Kubernetes: the work of scripts/slurm/dataset.sh as an
# indexed Job. Pod k of the Job solves shard JOB_COMPLETION_INDEX/SHARDS with
# `toast-solver dataset`, into /work/NAME-shard-<k> on a shared volume; the merge Job
# (created suspended) joins the shards and checks the result once the shards are done.
# The image is the repository's Dockerfile (docs/cluster.md, "Kubernetes").
#
#   kubectl apply -f scripts/k8s/dataset-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/toast-dataset
#   kubectl patch job toast-dataset-merge --type=merge -p '{"spec":{"suspend":false}}'
#   kubectl wait --for=condition=complete --timeout=1h job/toast-dataset-merge
#   kubectl logs job/toast-dataset-merge            # the `dataset info --check` report
#
# Change the dataset in the env of both Jobs (PROBLEM, SAMPLES, SEED, CHUNK_SIZE) and
# the shard count in both SHARDS and spec.completions of toast-dataset. A failed or
# evicted pod is replaced and runs the same command, which resumes from the chunks on
# the volume (backoffLimitPerIndex: retries per shard; an eviction or preemption,
# condition DisruptionTarget, is not counted). Each pod gets --jobs = its CPU limit;
# requests = limits make the pods Guaranteed, so that a kubelet with the static CPU
# manager policy gives them whole cores.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: toast-work
  labels:
    app.kubernetes.io/name: toast-rt
spec:
  # Every shard pod writes its own folder of it, from whichever node: a ReadWriteMany
  # class (NFS, CephFS, a cloud file store).
  accessModes: ["ReadWriteMany"]
  resources:
    requests:
      storage: 5Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: toast-dataset
  labels:
    app.kubernetes.io/name: toast-rt
spec:
  completionMode: Indexed
  completions: 4 # = SHARDS below
  parallelism: 4
  backoffLimitPerIndex: 3
  maxFailedIndexes: 0
  podFailurePolicy:
    rules:
      - action: Ignore
        onPodConditions:
          - type: DisruptionTarget
            status: "True"
  template:
    metadata:
      labels:
        app.kubernetes.io/name: toast-rt
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: toast-rt:latest
          command: ["/bin/bash", "-c"]
          args:
            - |
              set -euo pipefail
              echo "shard $JOB_COMPLETION_INDEX/$SHARDS on $(hostname), $JOBS worker(s), started $(date -u +%FT%TZ)"
              "$TOAST_BIN/toast-solver" dataset --problem "$PROBLEM" --samples "$SAMPLES" --seed "$SEED" \
                --chunk-size "$CHUNK_SIZE" --shard "$JOB_COMPLETION_INDEX/$SHARDS" --jobs "$JOBS" \
                --out "$WORKDIR/$NAME-shard-$JOB_COMPLETION_INDEX"
          env:
            - name: TOAST_BIN
              value: /opt/toast-rt/bin
            - name: WORKDIR
              value: /work
            - name: NAME
              value: rover
            - name: PROBLEM
              value: rover
            - name: SAMPLES
              value: "7200"
            - name: SEED
              value: "0"
            - name: CHUNK_SIZE
              value: "32"
            - name: SHARDS
              value: "4"
            - name: JOBS
              valueFrom:
                resourceFieldRef:
                  resource: limits.cpu
                  divisor: "1"
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              cpu: "2"
              memory: 1Gi
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: toast-work
---
apiVersion: batch/v1
kind: Job
metadata:
  name: toast-dataset-merge
  labels:
    app.kubernetes.io/name: toast-rt
spec:
  # Created suspended: started by `kubectl patch` once toast-dataset is complete.
  suspend: true
  backoffLimit: 3
  template:
    metadata:
      labels:
        app.kubernetes.io/name: toast-rt
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: toast-rt:latest
          command: ["/bin/bash", "-c"]
          args:
            - |
              set -euo pipefail
              out="$WORKDIR/$NAME"
              if [[ ! -f $out/dataset.json ]]; then
                dirs=()
                for ((i = 0; i < SHARDS; i++)); do dirs+=("$WORKDIR/$NAME-shard-$i"); done
                "$TOAST_BIN/toast-solver" dataset merge --out "$out" "${dirs[@]}"
              fi
              "$TOAST_BIN/toast-solver" dataset info "$out" --check | tee "$WORKDIR/$NAME.info.txt"
          env:
            - name: TOAST_BIN
              value: /opt/toast-rt/bin
            - name: WORKDIR
              value: /work
            - name: NAME
              value: rover
            - name: SHARDS
              value: "4"
          resources:
            requests:
              cpu: "1"
              memory: 1Gi
            limits:
              cpu: "1"
              memory: 1Gi
          volumeMounts:
            - name: work
              mountPath: /work
      volumes:
        - name: work
          persistentVolumeClaim:
            claimName: toast-work
