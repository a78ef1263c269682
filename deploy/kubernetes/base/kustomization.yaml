# mocastd on Kubernetes: kubectl apply -k deploy/kubernetes/base
# (with TLS and tokens: kubectl apply -k deploy/kubernetes/secure).
# The image is the one scripts/image builds (localhost/mocast:dev); push it
# to your registry and set its name here (kustomize edit set image ...).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
namespace: mocast
resources:
  - namespace.yaml
  - configmap.yaml
  - deployment.yaml
  - service.yaml
  - servicemonitor.yaml
