# kustomization.yaml - the circlemapd manifests as one kustomize base.
#
#   kubectl apply -k deploy/k8s            (or: kubectl kustomize deploy/k8s)
#
# Point `images` at the registry you pushed the Dockerfile's image to; put
# a namespace, other settings or patches in an overlay of your
# own that lists this directory under resources.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - pvc.yaml
  - deployment.yaml
  - service.yaml
images:
  - name: circlemapd
    newName: circlemapd
    newTag: 0.1.0
