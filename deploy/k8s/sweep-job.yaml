# An eddy sweep as a Kubernetes Indexed Job: SHARDS pods (completions), each flying one
# contiguous shard of the run list (JOB_COMPLETION_INDEX + 1 of --shards) into its own folder
# of a shared volume. Image: deploy/Dockerfile. Then merge the shards (see the README):
#   kubectl apply -f deploy/k8s/sweep-job.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/eddy-sweep
#   kubectl run eddy-sweep-merge --rm -i --restart=Never --image=eddy:latest \
#     --overrides='{"spec":{"volumes":[{"name":"out","persistentVolumeClaim":{"claimName":"eddy-sweep-out"}}],
#       "containers":[{"name":"m","image":"eddy:latest","args":["sweep","merge","/out/shard-0","/out/shard-1",
#       "/out/shard-2","/out/shard-3","--out","/out"],"volumeMounts":[{"name":"out","mountPath":"/out"}]}]}}'
# Change the sweep (a file in the image, /sweeps/*.toml, or one mounted from a ConfigMap),
# the shard count (completions, parallelism and --shards together) and the CPUs per pod
# (requests, = runs flown at once with --jobs) below.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: eddy-sweep-out
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests:
      storage: 5Gi
---
apiVersion: batch/v1
kind: Job
metadata:
  name: eddy-sweep
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimit: 8   # a pod that is evicted or killed starts again and flies only what its shard misses
  template:
    spec:
      restartPolicy: OnFailure
      containers:
        - name: sweep
          image: eddy:latest
          args:
            - sweep
            - run
            - /sweeps/envelope.toml
            - --shards
            - "4"
            - --jobs
            - "2"
            - --out
            - /out/shard-$(JOB_COMPLETION_INDEX)
          env:
            - name: JOB_COMPLETION_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.annotations['batch.kubernetes.io/job-completion-index']
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 2Gi
          volumeMounts:
            - name: out
              mountPath: /out
      volumes:
        - name: out
          persistentVolumeClaim:
            claimName: eddy-sweep-out
