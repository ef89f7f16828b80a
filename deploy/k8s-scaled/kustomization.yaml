# kustomization.yaml - the scaled variant of deploy/k8s (a sibling
# directory: kustomize refuses an overlay inside its base): three circlemapd
# replicas on one Redis (docs/scale-out.md), as an overlay of the base.
#
#   kubectl apply -k deploy/k8s-scaled
#
# What it changes: the Deployment runs 3 replicas with RollingUpdate, its
# jobs in Redis (--store redis://redis:6379/0, the password from the
# Secret redis-auth) and /data an emptyDir (only the upload spool); the
# base's PersistentVolumeClaim is dropped; a PodDisruptionBudget keeps 2
# replicas through voluntary disruptions; Redis runs as a StatefulSet of
# one with its append-only file (appendfsync always) on a PVC of its own.
#
# External Redis instead: delete redis.yaml from resources below and set
# CIRCLEMAPD_STORE in deployment-patch.yaml to its redis://HOST:PORT/DB
# (no TLS: rediss:// is refused, see docs/scale-out.md), and the Secret
# redis-auth to its password.
#
# Create the password before applying (never in a file in git):
#   kubectl create secret generic redis-auth --from-literal=password="$(openssl rand -hex 24)"
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - ../k8s
  - redis.yaml
  - pdb.yaml
patches:
  - path: deployment-patch.yaml
  - target:
      kind: PersistentVolumeClaim
      name: circlemapd-data
    patch: |-
      $patch: delete
      apiVersion: v1
      kind: PersistentVolumeClaim
      metadata:
        name: circlemapd-data
